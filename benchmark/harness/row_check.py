"""Hand-edited result rows, refused on read: the JSON list columns and the accuracy they give.

Every reader of results goes through :func:`check_rows`: :func:`~gslbench.benchmark.harness.
results_reader.read_results` (``compare``, ``table``, ``leaderboard``) and
:func:`~gslbench.benchmark.report.data.load_report_data` (``report``). Each ``ok`` row's JSON
list columns must parse as what the runner wrote (:data:`LIST_COLUMNS`), its labels must index
its ``rooms``, and its ``accuracy`` must be the one its ``y_true`` / ``y_pred`` give (over the
test sets of trained classes, ``y_true >= 0``). A file edited so that every row stays consistent
(predictions and accuracy changed together) is not detected: the store carries no signature.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from gslbench.datasets.errors import InputError

#: column -> the kind of items its JSON list holds
LIST_COLUMNS: dict[str, str] = {"rooms": "text", "unknown_rooms": "text", "y_true": "label", "y_pred": "label",
                                "scores": "number"}
#: the column of class names (label order) the labels index
CLASS_COLUMN = "rooms"
#: an accuracy may differ from the one its predictions give by float rounding only
ACCURACY_TOLERANCE = 1e-9


def _items_ok(items: list[Any], expected: str) -> bool:
    """Whether every item is of the kind (exact types: JSON gives no subclasses but ``bool`` of ``int``)."""
    if expected == "text":
        return all(type(v) is str for v in items)
    if expected == "label":
        return all(type(v) is int for v in items)
    return all(type(v) is float or type(v) is int or v is None for v in items)


def _parse(value: Any, kind: str) -> list[Any] | str:
    """The list, or the reason it is not one of ``kind``."""
    try:
        parsed = json.loads(value) if isinstance(value, str) else value
    except (json.JSONDecodeError, RecursionError):
        return "not JSON"
    if not isinstance(parsed, list):
        return "not a JSON list"
    if not _items_ok(parsed, kind):
        return {"text": "not a list of names", "label": "not a list of integer labels", "number": "not a list of numbers"}[kind]
    return parsed


def check_rows(frame: pd.DataFrame, path: Path, table: str = "results") -> None:
    """Refuse the first ``ok`` row whose list columns or accuracy were edited by hand.

    Parameters
    ----------
    frame : DataFrame
        Result rows as read (sqlite or CSV; text columns as ``str`` or ``None``).
    path : Path
        The file, for the message.
    table : str
        The table, for the message.

    Raises
    ------
    InputError
        One line naming the file, the column, the row (method, seed, condition) and the fix.
    """
    if "status" not in frame:
        return
    columns = [c for c in LIST_COLUMNS if c in frame]
    ok = frame[frame["status"] == "ok"]
    accuracies = pd.to_numeric(ok["accuracy"], errors="coerce") if "accuracy" in ok else pd.Series(math.nan, index=ok.index)
    for row, accuracy in zip(ok.to_dict("records"), accuracies):  # plain dicts: a Series per row is slow
        where = f"{path}: table {table}, row {row.get('method')} seed {row.get('seed')} condition {row.get('condition')}"
        fix = "the file was edited by hand: restore it or rerun into another --out"
        lists: dict[str, list[Any]] = {}
        for column in columns:
            value = row[column]
            if value is None or (isinstance(value, float) and math.isnan(value)):
                continue
            parsed = _parse(value, LIST_COLUMNS[column])
            if isinstance(parsed, str):
                raise InputError(f"{where}, column {column}: {parsed}; {fix}")
            lists[column] = parsed
        if "y_true" not in lists or "y_pred" not in lists:
            continue
        if len(lists["y_true"]) != len(lists["y_pred"]):
            raise InputError(f"{where}, column y_pred: {len(lists['y_pred'])} labels for {len(lists['y_true'])} test sets "
                             f"in y_true; {fix}")
        classes = lists.get(CLASS_COLUMN)
        n_classes = len(classes or ())
        for column in ("y_true", "y_pred"):
            if classes is not None and any(not -1 <= v < n_classes for v in lists[column]):
                raise InputError(f"{where}, column {column}: a label outside -1 .. {n_classes - 1} (rooms has {n_classes}); {fix}")
        known = [t >= 0 for t in lists["y_true"]]
        if any(known) and not math.isnan(accuracy):
            given = sum(t == p for t, p, k in zip(lists["y_true"], lists["y_pred"], known) if k) / sum(known)
            if abs(given - accuracy) > ACCURACY_TOLERANCE:
                raise InputError(f"{where}, column accuracy: {accuracy:.6g}, but its y_true and y_pred give {given:.6g}; {fix}")
