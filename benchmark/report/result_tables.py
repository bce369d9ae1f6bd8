"""Results as tables: accuracy ± CI, cost and the number of sets, per variant, per room or per
test condition, from one or several results frames (``gslbench table``, the report's
per-room section, the reports' leaderboard).

Every accuracy is the mean over seeds of a per-seed accuracy, with the 95 % Student-t half-width
of :func:`gslbench.benchmark.report.data.mean_ci` (NaN with one seed). A room's per-seed accuracy
is the share of that room's test sets predicted right (trained rooms only: an unknown room's
sets have ``y_true = -1``). Only ``status = "ok"`` rows count.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from gslbench.benchmark.report import data as rd

#: columns of :func:`by_method`
METHOD_COLUMNS = ["results", "method", "variant", "seeds", "not_ok", "sets", "accuracy_pct", "accuracy_ci",
                  "connections", "prepare_ms_per_set", "train_s"]
#: columns of :func:`by_room` and :func:`by_condition` (``group``: the room or the condition)
GROUP_COLUMNS = ["results", "method", "variant", "group", "seeds", "sets", "accuracy_pct", "accuracy_ci"]

#: TeX's special characters and their escapes
_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
        "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def tex_escape(text: str) -> str:
    """``text`` with TeX's special characters escaped."""
    return "".join(_TEX.get(c, c) for c in str(text))


def accuracy(mean: float, ci: float, fmt: str) -> str:
    """``83.67 ± 1.99`` (``n/a`` for one seed; ``$\\pm$`` in LaTeX); empty when there is no value."""
    if mean is None or math.isnan(mean):
        return ""
    pm = r"$\pm$" if fmt == "latex" else "±"
    return f"{mean:.2f} {pm} {'n/a' if ci is None or math.isnan(ci) else f'{ci:.2f}'}"


def text_cell(value: str, fmt: str) -> str:
    """``value`` as a table cell of ``fmt`` (escaped for LaTeX)."""
    return tex_escape(value) if fmt == "latex" else value


def group_table(frame: pd.DataFrame, fmt: str, several: bool, group: str,
                cells: list[str] | None = None) -> pd.DataFrame:
    """A ``--by room`` or ``--by condition`` frame pivoted: rows = groups, a column per variant.

    ``cells``: each row's cell text (default: accuracy ± CI in ``fmt``)."""
    column = [f"{r}: {v}" if several else v for r, v in zip(frame["results"], frame["variant"])]
    if cells is None:
        cells = [accuracy(m, c, fmt) for m, c in zip(frame["accuracy_pct"], frame["accuracy_ci"])]
    frame = frame.assign(column=column, cell=cells)
    groups = list(dict.fromkeys(frame["group"]))
    if group == "condition":
        groups.sort(key=condition_order)
    columns = list(dict.fromkeys(frame["column"]))
    wide = frame.pivot_table(index="group", columns="column", values="cell", aggfunc="first").reindex(
        index=groups, columns=columns).fillna("")
    wide.insert(0, group, [text_cell(g, fmt) for g in wide.index])
    wide.columns = [group, *columns]  # headers: escaped by :func:`latex`
    return wide.reset_index(drop=True)


def report_data(results: pd.DataFrame, name: str = "") -> rd.ReportData:
    """A results frame (:func:`gslbench.benchmark.harness.results_reader.read_results`) as report data
    without run records (method order: alphabetical)."""
    return rd.ReportData(results_dir=Path(name or "."), results=results, runs=pd.DataFrame(), config={})


def by_method(frames: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per results folder and variant: accuracy on the main test sets and cost.

    ``sets``: test sets over all seeds; ``not_ok``: failed or skipped seeds; ``connections``:
    the largest of the seeds (NaN when unknown).
    """
    rows = []
    for name, results in frames.items():
        data = report_data(results, name)
        table = rd.summary(data)
        sets = data.ok_test.groupby(["method", "params"])["n_test"].sum()
        for _, r in table.iterrows():
            rows.append({"results": name, "method": r["method"], "variant": r["variant"], "seeds": int(r["seeds"]),
                         "not_ok": int(r["not_ok"]), "sets": int(sets.get((r["method"], r["params"]), 0)),
                         "accuracy_pct": r["accuracy_pct"], "accuracy_ci": r["accuracy_ci"],
                         "connections": r["connections_max"], "prepare_ms_per_set": r["prepare_ms"],
                         "train_s": r["train_s"]})
    return pd.DataFrame(rows, columns=METHOD_COLUMNS)


def _variants(data: rd.ReportData, variants: str) -> pd.DataFrame:
    table = rd.summary(data)
    return rd.best_variants(table) if variants == "best" else table


def room_accuracy(results: pd.DataFrame, method: str, params: str) -> pd.DataFrame:
    """A variant's accuracy per room on its main test sets, over seeds.

    Returns
    -------
    DataFrame
        Columns ``group`` (the room, class order), ``seeds`` (results: seeds, times the source's
        datasets per seed), ``sets`` (test sets over seeds), ``correct`` (of those, recognised),
        ``accuracy_pct``, ``accuracy_ci``. Empty when no row stores its labels.
    """
    t = results[(results["condition"] == "test") & (results["status"] == "ok") & (results["method"] == method)
                & (results["params"] == params)]
    t = t[t["rooms"].notna() & t["y_true"].notna() & t["y_pred"].notna()]
    per_room: dict[str, list[float]] = {}
    sets: dict[str, int] = {}
    correct: dict[str, int] = {}
    for rooms_json, y_true, y_pred in zip(t["rooms"], t["y_true"], t["y_pred"]):
        rooms = json.loads(rooms_json)
        true, pred = np.asarray(json.loads(y_true), int), np.asarray(json.loads(y_pred), int)
        for label, room in enumerate(rooms):
            mine = true == label
            if mine.any():
                per_room.setdefault(room, []).append(100.0 * float(np.mean(pred[mine] == label)))
                sets[room] = sets.get(room, 0) + int(mine.sum())
                correct[room] = correct.get(room, 0) + int(np.sum(pred[mine] == label))
    rows = []
    for room, values in per_room.items():
        acc, ci = rd.mean_ci(values)
        rows.append({"group": room, "seeds": len(values), "sets": sets[room], "correct": correct[room],
                     "accuracy_pct": acc, "accuracy_ci": ci})
    return pd.DataFrame(rows, columns=["group", "seeds", "sets", "correct", "accuracy_pct", "accuracy_ci"])


def by_room(frames: dict[str, pd.DataFrame], variants: str = "best") -> pd.DataFrame:
    """Accuracy per room of each method's best variant (``variants="all"``: every variant)."""
    rows = []
    for name, results in frames.items():
        for _, v in _variants(report_data(results, name), variants).iterrows():
            per_room = room_accuracy(results, v["method"], v["params"])
            rows += [{"results": name, "method": v["method"], "variant": v["variant"], **r}
                     for r in per_room.to_dict("records")]
    return pd.DataFrame(rows, columns=GROUP_COLUMNS)


def condition_order(condition: str) -> tuple:
    """``test`` first, then the robustness conditions by axis name and value, ``none`` last."""
    parsed = rd.parse_condition(condition)
    if condition == "test":
        return (0, "", 0.0)
    if parsed is None:
        return (3, condition, 0.0)
    axis, value = parsed
    return (2 if axis == "none" else 1, axis, value)


def by_condition(frames: dict[str, pd.DataFrame], variants: str = "best") -> pd.DataFrame:
    """Accuracy of each method's best variant (or every variant) on every test condition."""
    rows = []
    for name, results in frames.items():
        ok = results[results["status"] == "ok"]
        for _, v in _variants(report_data(results, name), variants).iterrows():
            mine = ok[(ok["method"] == v["method"]) & (ok["params"] == v["params"])]
            for condition in sorted(set(mine["condition"]), key=condition_order):
                g = mine[mine["condition"] == condition]
                acc, ci = rd.mean_ci(100.0 * g["accuracy"])
                rows.append({"results": name, "method": v["method"], "variant": v["variant"], "group": condition,
                             "seeds": len(g), "sets": int(g["n_test"].sum()), "accuracy_pct": acc, "accuracy_ci": ci})
    return pd.DataFrame(rows, columns=GROUP_COLUMNS)
