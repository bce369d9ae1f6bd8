"""The report's tours section: the room after a walk through 1, 2, 3, 5 rooms (issue 23).

Shown when the results have a ``tour_rooms`` column with more than one value (the buildings
source's ``tour_rooms`` axis, :mod:`gslbench.datasets.buildings.tours`). Per building and
variant the accuracy of the current room after each tour length, with 95 % Wilson intervals
over the building's test sets (one seed) or Student-t over seeds; the check that every
single-room method predicts the same at every tour length (the test sets are the same, so the
gain of a tour method is measured on equal terms); the targets; the hardest building's
confusion after 1 and after 3 rooms; and the cost per tour.
"""

from __future__ import annotations


import numpy as np
import pandas as pd

from gslbench.benchmark.report.buildings import accuracy_cell, draw_confusion, interval_text, room_confusion
from gslbench.benchmark.report.context import ReportContext
from gslbench.benchmark.report.regimes import reads_tours, with_floor_plan
from gslbench.benchmark.report.tables import md_text
from gslbench.datasets.safe_io import safe_file_name

#: the targets of issue 23: (tour length, accuracy) the best method without the floor plan reaches in every building
TARGETS = ((3, 0.99), (5, 0.995))
#: the confusion matrices are drawn after these tour lengths (the nearest measured ones)
CONFUSION_AFTER = (1, 3)


def _rows(ctx: ReportContext) -> pd.DataFrame | None:
    r = ctx.data.results
    if "tour_rooms" not in r.columns or r["tour_rooms"].nunique() < 2:
        return None
    t = r[(r["condition"] == "test") & (r["status"] == "ok") & r["tour_rooms"].notna() & r["building"].notna()]
    if t.empty:
        return None
    t = t.assign(tour_rooms=t["tour_rooms"].astype(int))
    # one row per (building, variant, k, seed): other dataset settings (doors, test doors, furniture) label the building
    settings = [c for c in ("doors", "test_doors", "test_furniture") if c in t.columns and t[c].fillna("").nunique() > 1]
    if settings:
        t = t.assign(building=t["building"] + " (" + t[settings].fillna("").astype(str).agg(", ".join, axis=1) + ")")
    return t


def tours(ctx: ReportContext) -> str | None:
    """The tours section (module docstring), or ``None`` without tours."""
    t = _rows(ctx)
    if t is None:
        return None
    lengths = sorted(set(t["tour_rooms"]))
    names = sorted(set(t["building"]))
    variants = [v for v in ctx.best["variant"] if v in set(t["variant"])] if not ctx.best.empty else sorted(set(t["variant"]))
    variants += sorted(set(t["variant"]) - set(variants))
    plan = set(t.loc[with_floor_plan(t), "variant"])
    tour_variants = [v for v in variants if reads_tours(str(t.loc[t["variant"] == v, "method"].iloc[0]))]
    parts = [
        "## Tours: the room after a walk through several",
        ("Each test set is the last room of a tour: the robot mapped the rooms before it and drove on through the "
         "building's doors (the room graph of `gslbench show BUILDING --graph`); a tour of k rooms has k − 1 earlier "
         "rooms drawn backwards along the graph, each with a run of its own at the test condition, and the "
         "dead-reckoned drive between them. The test sets themselves are those of single rooms (k = 1), so a "
         "single-room method sees the same data at every k; `tour` variants filter their base method's scores over "
         "the tour (docs/reference/methods-builtin.md, tour). A room that no drive enters ends its tours early."),
        _same_predictions(t, variants, tour_variants, lengths),
        f"Accuracy (%) of the current room after k rooms ({interval_text(t)}):",
        _table(t, names, variants, lengths),
        _targets(t, names, [v for v in variants if v not in plan], lengths),
    ]
    hardest = _hardest(t, names, _hardest_candidates(variants, tour_variants, plan), lengths)
    if hardest is not None:
        parts.append(_confusions(ctx, t, *hardest, lengths))
    parts.append(_cost(t, variants, lengths))
    return "\n\n".join(p for p in parts if p)


def _same_predictions(t: pd.DataFrame, variants: list[str], tour_variants: list[str], lengths: list[int]) -> str:
    """Whether each single-room variant predicts every test set the same at every tour length."""
    checked = same = 0
    differ = []
    for v in [v for v in variants if v not in tour_variants]:
        g = t[t["variant"] == v]
        for (building, _seed), h in g.groupby(["building", "seed"]):
            first = h[h["tour_rooms"] == lengths[0]]
            for k in lengths[1:]:
                other = h[h["tour_rooms"] == k]
                if first.empty or other.empty:
                    continue
                checked += 1
                if first["y_pred"].iloc[0] == other["y_pred"].iloc[0] and first["y_true"].iloc[0] == other["y_true"].iloc[0]:
                    same += 1
                else:
                    differ.append(f"{v} on {building} at k = {k}")
    if not checked:
        return ""
    verdict = ("identical in every one" if same == checked
               else f"identical in {same}; they differ in {', '.join(differ[:5])}{' …' if len(differ) > 5 else ''}")
    return (f"**Equal terms.** The single-room methods' predictions at k > {lengths[0]} against k = {lengths[0]}, "
            f"per building and seed ({checked} comparisons): {verdict}.")


def _table(t: pd.DataFrame, names: list[str], variants: list[str], lengths: list[int]) -> str:
    lines = ["| building | method | " + " | ".join(f"k = {k}" for k in lengths) + " |", "|---|---|" + "---|" * len(lengths)]
    for name in names:
        for v in variants:
            g = t[(t["building"] == name) & (t["variant"] == v)]
            if g.empty:
                continue
            lines.append(f"| {md_text(name)} | {md_text(v)} | " + " | ".join(accuracy_cell(g[g["tour_rooms"] == k]) for k in lengths) + " |")
    for v in variants:  # the mean over buildings
        g = t[t["variant"] == v]
        means = [g[g["tour_rooms"] == k].groupby("building")["accuracy"].mean() for k in lengths]
        cells = [f"{m.mean() * 100:.1f} ({len(m)})" if len(m) else "–" for m in means]
        lines.append(f"| **mean over buildings** (count) | {md_text(v)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _targets(t: pd.DataFrame, names: list[str], variants: list[str], lengths: list[int]) -> str:
    out = []
    for k, goal in TARGETS:
        if k not in lengths:
            out.append(f"- after {k} rooms ≥ {goal * 100:g} % in every building: not measured (no k = {k}).")
            continue
        best = t[(t["tour_rooms"] == k) & t["variant"].isin(variants)].groupby(["building", "variant"])["accuracy"].mean()
        per = best.groupby("building").max().reindex(names)
        missed = [f"{md_text(n)} {per[n] * 100:.1f} %" for n in names if pd.notna(per[n]) and per[n] < goal]
        verdict = "**met**" if not missed else f"**missed** in {len(missed)} of {per.notna().sum()}: {', '.join(missed)}"
        out.append(f"- after {k} rooms ≥ {goal * 100:g} % in every building (the best method without the floor plan): {verdict}.")
    return "**Targets (issue 23).**\n\n" + "\n".join(out)


def _hardest_candidates(variants: list[str], tour_variants: list[str], plan: set[str]) -> list[str]:
    """The variants that decide the hardest building: the tour variants without the floor plan (the
    targets' regime), else every tour variant, else every variant."""
    return [v for v in tour_variants if v not in plan] or tour_variants or variants


def _hardest(t: pd.DataFrame, names: list[str], variants: list[str], lengths: list[int]) -> tuple[str, str] | None:
    """The building where the best of ``variants`` is least accurate after the longest tour, and that variant."""
    g = t[(t["tour_rooms"] == lengths[-1]) & t["variant"].isin(variants)]
    if g.empty:
        return None
    best = g.groupby(["building", "variant"])["accuracy"].mean()
    building = str(best.groupby("building").max().idxmin())
    return building, str(best[building].idxmax())


def _confusions(ctx: ReportContext, t: pd.DataFrame, building: str, variant: str, lengths: list[int]) -> str:
    after = sorted({min(lengths, key=lambda k: abs(k - c)) for c in CONFUSION_AFTER})
    out = [f"### Hardest building: {md_text(building)}",
           f"The building where the best tour variant without the floor plan is least accurate after {lengths[-1]} rooms; confusion of "
           f"{md_text(variant)} after {' and after '.join(map(str, after))} rooms (test sets summed over seeds; rows "
           "true room, columns predicted room, room numbers)."]
    for k in after:
        g = t[(t["building"] == building) & (t["variant"] == variant) & (t["tour_rooms"] == k)]
        g = g[g["y_true"].notna() & g["y_pred"].notna()]
        if g.empty:
            continue
        rooms, counts = room_confusion(g)
        out.append(ctx.figure(safe_file_name(f"tours_confusion_{building}_k{k}", ".png"),
                              f"{md_text(building)}, {md_text(variant)}, after {k} room{'s' if k > 1 else ''}: "
                              f"{np.trace(counts)} of {counts.sum()} test sets right.",
                              lambda path, c=counts, r=rooms, k=k: draw_confusion(path, c, r, f"{building}: {variant}, k = {k}")))
    return "\n\n".join(out)


def _cost(t: pd.DataFrame, variants: list[str], lengths: list[int]) -> str:
    """Milliseconds per tour (preprocessing and prediction of all its rooms) and training seconds, median over buildings."""
    per_tour = t["prepare_ms_per_set"].fillna(0) + 1000 * t["predict_s"] / t["n_test"]
    t = t.assign(per_tour_ms=per_tour)
    lines = ["| method | " + " | ".join(f"k = {k}: ms per tour" for k in lengths) + " | training (s) |",
             "|---|" + "---|" * (len(lengths) + 1)]
    for v in variants:
        g = t[t["variant"] == v]
        cells = [f"{g.loc[g['tour_rooms'] == k, 'per_tour_ms'].median():.0f}" if (g["tour_rooms"] == k).any() else "–"
                 for k in lengths]
        lines.append(f"| {md_text(v)} | " + " | ".join(cells) + f" | {g['train_s'].median():.1f} |")
    return ("**Cost per tour** (median over buildings; preprocessing and prediction of every room of the tour, on "
            "the machine of [Run facts](#run-facts)):\n\n" + "\n".join(lines))
