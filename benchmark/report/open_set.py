"""The unknown-room study's numbers: rejecting rooms never trained on by a threshold on the top score.

A test set is *accepted* when its top class score (``scores`` column: the highest output of
``decision_function``, else of ``predict_proba``) is at least a threshold, else *rejected* as an
unknown room. Sweeping the threshold trades the acceptance of trained ("known") rooms' test sets
against the rejection of the withheld rooms' sets (``y_true`` = -1). Each seed is a separately
trained model with its own score scale, so the sweep is per seed, indexed by known acceptance,
and averaged over seeds at equal acceptance.

The curve's points read their thresholds off the test sets' own scores: the curve describes the
trade-off. The operating point a robot would use is the threshold chosen on its training data
(``score_threshold``: cross-validation over the training sets,
:mod:`gslbench.benchmark.harness.operating_point`); the report gives what that threshold does on
the test sets: the known sets it accepts and the unknown sets it lets through (false positives).
"""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pandas as pd
from sklearn.metrics import roc_auc_score

from gslbench.benchmark.harness.operating_point import ACCEPTANCE
from gslbench.benchmark.report.data import ReportData, mean_ci

#: known-acceptance levels of the curves (fractions)
GRID = np.linspace(0.0, 1.0, 101)
#: the operating point the table reports: this fraction of known rooms' test sets accepted
OPERATING_ACCEPTANCE = ACCEPTANCE


def open_set_rows(data: ReportData) -> pd.DataFrame:
    """The successful ``test`` rows of cells trained without some rooms (``unknown_rooms`` set)."""
    t = data.ok_test
    return t[t["unknown_rooms"].notna()]


def seed_arrays(row: pd.Series) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(top scores, true labels, predicted labels) of one row; ``None`` when it has no scores."""
    if not isinstance(row["scores"], str):
        return None
    return (np.asarray(json.loads(row["scores"]), float), np.asarray(json.loads(row["y_true"]), int),
            np.asarray(json.loads(row["y_pred"]), int))


def at_acceptance(scores: np.ndarray, y_true: np.ndarray, y_pred: np.ndarray, level: float) -> dict[str, float]:
    """The threshold that accepts ``level`` of the known test sets (ties may accept a few more), and its outcome.

    Returns
    -------
    dict
        ``threshold``, ``accepted`` (fraction of known sets with score >= threshold),
        ``rejected`` (fraction of unknown sets below it), ``accuracy`` (correct among the
        accepted known sets; NaN when none is accepted).
    """
    known = y_true >= 0
    k = np.sort(scores[known])[::-1]
    n_accept = math.ceil(level * len(k) - 1e-9)
    threshold = math.inf if n_accept == 0 else float(k[n_accept - 1])
    accepted = known & (scores >= threshold)
    correct = y_pred[accepted] == y_true[accepted]
    return {"threshold": threshold, "accepted": float(accepted.sum() / known.sum()),
            "rejected": float(np.mean(scores[~known] < threshold)) if (~known).any() else math.nan,
            "accuracy": float(correct.mean()) if len(correct) else math.nan}


def at_threshold(scores: np.ndarray, y_true: np.ndarray, threshold: float) -> dict[str, float]:
    """Known test sets accepted and unknown test sets accepted (false positives) at a given threshold."""
    known = y_true >= 0
    return {"accepted": float(np.mean(scores[known] >= threshold)) if known.any() else math.nan,
            "false_positive": float(np.mean(scores[~known] >= threshold)) if (~known).any() else math.nan}


def _training_points(rows: pd.DataFrame) -> list[dict[str, float]]:
    """:func:`at_threshold` of each row whose threshold was chosen on training data."""
    points = []
    for _, r in rows.iterrows():
        arrays = seed_arrays(r)
        threshold = r.get("score_threshold")
        if arrays is not None and threshold is not None and pd.notna(threshold):
            points.append(at_threshold(arrays[0], arrays[1], float(threshold)))
    return points


def curves(data: ReportData, variants: pd.DataFrame) -> pd.DataFrame:
    """Unknown rejection and accepted-known accuracy vs known acceptance, mean over seeds.

    Returns
    -------
    DataFrame
        Columns ``method, variant, accepted, rejected, accuracy`` (fractions; ``accepted`` the
        :data:`GRID` level), for the variants (rows of :func:`gslbench.benchmark.report.data.summary`)
        with scores.
    """
    rows = open_set_rows(data)
    out = []
    for _, v in variants.iterrows():
        mine = rows[(rows["method"] == v["method"]) & (rows["params"] == v["params"])]
        per_seed = [a for a in (seed_arrays(r) for _, r in mine.iterrows()) if a is not None]
        if not per_seed:
            continue
        for level in GRID:
            points = [at_acceptance(*a, level) for a in per_seed]
            out.append({"method": v["method"], "variant": v["variant"], "accepted": float(level),
                        "rejected": float(np.nanmean([p["rejected"] for p in points])),
                        "accuracy": float(np.nanmean([p["accuracy"] for p in points]))
                        if any(not math.isnan(p["accuracy"]) for p in points) else math.nan})
    return pd.DataFrame(out, columns=["method", "variant", "accepted", "rejected", "accuracy"])


def summary(data: ReportData, variants: pd.DataFrame) -> pd.DataFrame:
    """One row per variant: how well its top score separates unknown rooms, and the operating point.

    Columns: ``method, variant, seeds, source`` (score source, ``None`` if the method has
    none), ``auroc, auroc_ci`` (probability that a known set scores above an unknown one),
    ``accepted, rejected, accuracy`` and their ``_ci`` (percent, at
    :data:`OPERATING_ACCEPTANCE`), ``closed_pct, closed_ci`` (accuracy on known rooms without
    a threshold), ``train_accepted, train_false_positive`` and their ``_ci`` (percent of known
    test sets accepted and of unknown test sets accepted, at the threshold chosen on training
    data; NaN for rows without one), ``taken_for`` (the rooms the unknown sets are predicted as,
    most frequent first, with their share).
    """
    rows = open_set_rows(data)
    out = []
    for _, v in variants.iterrows():
        mine = rows[(rows["method"] == v["method"]) & (rows["params"] == v["params"])]
        if mine.empty:
            continue
        sources = sorted({s for s in mine["score_source"] if isinstance(s, str)})
        per_seed = [a for a in (seed_arrays(r) for _, r in mine.iterrows()) if a is not None]
        aurocs = [roc_auc_score(t >= 0, s) for s, t, _ in per_seed if (t >= 0).any() and (t < 0).any()]
        points = [at_acceptance(*a, OPERATING_ACCEPTANCE) for a in per_seed]
        entry = {"method": v["method"], "variant": v["variant"], "seeds": len(mine),
                 "source": ", ".join(sources) or None, "taken_for": _taken_for(mine)}
        entry["auroc"], entry["auroc_ci"] = mean_ci(aurocs)
        for key in ("accepted", "rejected", "accuracy"):
            entry[key], entry[f"{key}_ci"] = mean_ci([100.0 * p[key] for p in points])
        entry["closed_pct"], entry["closed_ci"] = mean_ci(100.0 * mine["accuracy"].astype(float))
        trained = _training_points(mine)
        for key in ("accepted", "false_positive"):
            entry[f"train_{key}"], entry[f"train_{key}_ci"] = mean_ci([100.0 * p[key] for p in trained])
        out.append(entry)
    return pd.DataFrame(out)


def _taken_for(rows: pd.DataFrame) -> str:
    """``"room (share %)"`` of the predictions for unknown test sets, most frequent first (top 3)."""
    counts: Counter[str] = Counter()
    for _, r in rows.iterrows():
        rooms = json.loads(r["rooms"])
        y_true, y_pred = np.asarray(json.loads(r["y_true"])), np.asarray(json.loads(r["y_pred"]))
        counts.update(rooms[p] for p in y_pred[y_true < 0])
    total = sum(counts.values())
    ranked = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))[:3]
    return ", ".join(f"{room} ({100.0 * n / total:.0f} %)" for room, n in ranked) if total else "—"


def unknown_room_names(data: ReportData) -> list[str]:
    """The rooms withheld from training in the open-set rows (sorted, distinct)."""
    names: set[str] = set()
    for text in open_set_rows(data)["unknown_rooms"].dropna():
        names.update(json.loads(text))
    return sorted(names)
