"""Results as tables: accuracy ± CI, cost and the number of sets, per variant, per room or per
test condition, from one or several results frames (``gslbench table``, the report's
per-room section, the reports' leaderboard).

Every accuracy is the mean over seeds of a per-seed accuracy, with the 95 % Student-t half-width
of :func:`gslbench.benchmark.report.data.mean_ci` (NaN with one seed); with a single result, the
95 % Wilson interval over its test sets (``ci_low``, ``ci_high``, ``ci_kind = "wilson"``). A room's per-seed accuracy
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
from gslbench.benchmark.report.paired import paired_test
from gslbench.benchmark.report.regimes import with_floor_plan

#: columns of :func:`by_method`
METHOD_COLUMNS = ["results", "method", "params", "variant", "seeds", "datasets", "not_ok", "sets", "accuracy_pct",
                  "accuracy_ci", "ci_low", "ci_high", "ci_kind", "connections", "prepare_ms_per_set",
                  "predict_ms_per_set", "total_ms_per_query", "train_s"]
#: columns of :func:`by_room` and :func:`by_condition` (``group``: the room or the condition)
GROUP_COLUMNS = ["results", "method", "variant", "group", "seeds", "sets", "accuracy_pct", "accuracy_ci",
                 "ci_low", "ci_high", "ci_kind"]
#: columns of :func:`versus`
VERSUS_COLUMNS = ["results", "method", "variant", "vs", "paired_sets", "differ", "only_vs", "only_variant", "p_value"]

#: TeX's special characters and their escapes
_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
        "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def tex_escape(text: str) -> str:
    """``text`` with TeX's special characters escaped."""
    return "".join(_TEX.get(c, c) for c in str(text))


def accuracy(mean: float, ci: float, fmt: str, low: float = math.nan, high: float = math.nan,
             kind: str = "") -> str:
    """``83.67 ± 1.99`` (``$\\pm$`` in LaTeX), or ``83.67 [80.12–86.70]`` (a Wilson interval:
    ``kind = "wilson"``); ``n/a`` for a missing half-width; empty when there is no value."""
    if mean is None or math.isnan(mean):
        return ""
    if kind == "wilson":
        dash = "--" if fmt == "latex" else "\N{EN DASH}"
        return f"{mean:.2f} [{low:.2f}{dash}{high:.2f}]"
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
        cells = [accuracy(m, c, fmt, lo, hi, k) for m, c, lo, hi, k in
                 zip(frame["accuracy_pct"], frame["accuracy_ci"], frame["ci_low"], frame["ci_high"], frame["ci_kind"])]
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

    ``seeds``: distinct seeds; ``datasets``: results (seeds times the source's datasets per seed);
    ``sets``: test sets over all of them; ``not_ok``: failed or skipped results; ``connections``:
    the largest of the seeds (NaN when unknown); ``total_ms_per_query``: preprocessing plus
    prediction per test set. Rows in folder order, then most accurate first (ties: the cheaper
    query, then the label).
    """
    rows = []
    for name, results in frames.items():
        data = report_data(results, name)
        table = rd.summary(data)
        sets = data.ok_test.groupby(["method", "params"])["n_test"].sum()
        mine = []
        for _, r in table.iterrows():
            mine.append({"results": name, "method": r["method"], "params": r["params"], "variant": r["variant"],
                         "seeds": int(r["seeds"]), "datasets": int(r["results"]), "not_ok": int(r["not_ok"]),
                         "sets": int(sets.get((r["method"], r["params"]), 0)),
                         "accuracy_pct": r["accuracy_pct"], "accuracy_ci": r["accuracy_ci"], "ci_low": r["ci_low"],
                         "ci_high": r["ci_high"], "ci_kind": r["ci_kind"], "connections": r["connections_max"],
                         "prepare_ms_per_set": r["prepare_ms"], "predict_ms_per_set": r["predict_ms"],
                         "total_ms_per_query": r["total_ms"], "train_s": r["train_s"]})
        mine.sort(key=lambda r: (-r["accuracy_pct"], math.inf if pd.isna(r["total_ms_per_query"])
                                 else r["total_ms_per_query"], r["variant"]))
        rows += mine
    return pd.DataFrame(rows, columns=METHOD_COLUMNS)


def resolve_variant(table: pd.DataFrame, name: str) -> pd.Series | None:
    """The row of :func:`by_method` (one folder) that ``name`` names: ``"best"`` (the most accurate
    variant of a method without the floor plan), a variant label, or a method (its best variant)."""
    if table.empty:
        return None
    if name == "best":
        ranked = table[~with_floor_plan(table)]
        return (ranked if len(ranked) else table).iloc[0]
    for column in ("variant", "method"):
        hit = table[table[column] == name]
        if len(hit):
            return hit.iloc[0]
    return None


def versus(frames: dict[str, pd.DataFrame], table: pd.DataFrame, name: str) -> pd.DataFrame:
    """The exact McNemar test (:mod:`gslbench.benchmark.report.paired`) of every variant of
    :func:`by_method`'s ``table`` against the one ``name`` names, in each folder.

    Columns :data:`VERSUS_COLUMNS`: ``only_vs`` sets the named variant got right and this one
    wrong, ``only_variant`` the other way round; the named variant's own row is left out, and a
    folder where ``name`` names nothing has no row.
    """
    rows = []
    for folder, results in frames.items():
        mine = table[table["results"] == folder]
        ref = resolve_variant(mine, name)
        if ref is None:
            continue
        for _, r in mine.iterrows():
            if (r["method"], r["params"]) == (ref["method"], ref["params"]):
                continue
            test = paired_test(results, (ref["method"], ref["params"]), (r["method"], r["params"]))
            rows.append({"results": folder, "method": r["method"], "variant": r["variant"], "vs": ref["variant"],
                         "paired_sets": test.sets if test else 0, "differ": test.differ if test else 0,
                         "only_vs": test.only_a if test else 0, "only_variant": test.only_b if test else 0,
                         "p_value": test.p_value if test else math.nan})
    return pd.DataFrame(rows, columns=VERSUS_COLUMNS)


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
        low, high, kind = acc - ci, acc + ci, "t"
        if len(values) == 1:
            low, high = (100.0 * x for x in rd.wilson(correct[room], sets[room]))
            kind = "wilson"
        rows.append({"group": room, "seeds": len(values), "sets": sets[room], "correct": correct[room],
                     "accuracy_pct": acc, "accuracy_ci": ci, "ci_low": low, "ci_high": high, "ci_kind": kind})
    return pd.DataFrame(rows, columns=["group", "seeds", "sets", "correct", "accuracy_pct", "accuracy_ci", "ci_low",
                                       "ci_high", "ci_kind"])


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
                acc, ci, low, high, kind = rd.accuracy_interval(g)
                rows.append({"results": name, "method": v["method"], "variant": v["variant"], "group": condition,
                             "seeds": len(g), "sets": int(g["n_test"].sum()), "accuracy_pct": acc, "accuracy_ci": ci,
                             "ci_low": low, "ci_high": high, "ci_kind": kind})
    return pd.DataFrame(rows, columns=GROUP_COLUMNS)
