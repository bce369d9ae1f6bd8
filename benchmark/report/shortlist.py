"""The shortlist section (issue 27): where a method's shortlist left true rooms out.

A method with a shortlist (``shortlists(X)``: driftmatch, frontier, the Kohonen's option) aligns
each test set against the k likeliest rooms only; the runner stores each cell's recall@k
(``shortlist_recall``: the share of its test sets whose true room was on the list; 100 % when
every room is aligned). A set whose true room is off the list cannot be recognised, so recall@k
bounds the accuracy the full search could reach. The section is shown when some cell's recall, at
any test condition, is below 100 %, the case where the list cost sets; it gives, per variant whose
list lost a set and per condition, the cells, their rooms, the cells whose list lost a set and the
mean and lowest recall (with its dataset).
"""

from __future__ import annotations

import pandas as pd

from gslbench.benchmark.report.context import ReportContext
from gslbench.benchmark.report.tables import markdown
from gslbench.benchmark.report.training_failure import trained_rooms


def _dataset(row: pd.Series) -> str:
    """The row's dataset as a reader knows it: its building (and doors), else its seed."""
    building = row.get("building")
    if isinstance(building, str) and building:
        doors = row.get("doors")
        return f"{building} (doors {doors})" if isinstance(doors, str) and doors else building
    return f"seed {int(row['seed'])}"


def shortlist(ctx: ReportContext) -> str | None:
    """The shortlist section (module docstring), or ``None`` when no list left a true room out."""
    r = ctx.data.results
    if "shortlist_recall" not in r.columns:
        return None
    t = r[(r["status"] == "ok") & r["shortlist_recall"].notna()]
    lossy = set(t.loc[t["shortlist_recall"] < 1.0, "variant"])
    if not lossy:
        return None
    t = t[t["variant"].isin(lossy)]
    t = t.assign(n_rooms=[trained_rooms(x) for x in t["rooms"]])
    lines = []
    for (variant, condition), g in t.groupby(["variant", "condition"], sort=True):
        low = g.loc[g["shortlist_recall"].idxmin()]
        lowest = 100 * low["shortlist_recall"]
        lines.append({
            "Variant": variant,
            "Condition": condition,
            "Cells": len(g),
            "Rooms per cell": f"{g['n_rooms'].min()}–{g['n_rooms'].max()}" if g["n_rooms"].nunique() > 1 else str(g["n_rooms"].iloc[0]),
            "Cells whose list lost a set": int((g["shortlist_recall"] < 1.0).sum()),
            "Mean recall@k %": f"{100 * g['shortlist_recall'].mean():.2f}",
            "Lowest recall@k %": f"{lowest:.2f} ({_dataset(low)})" if lowest < 100 else "100.00",
        })
    return "\n\n".join([
        "## Shortlist",
        ("Some methods align each test set against a shortlist of the rooms likeliest by a cheap descriptor "
         "(docs/speed.md, \"The shortlist default\"): recall@k is the share of a cell's test sets whose true room "
         "was on the list (100 % when every room is aligned, as up to k rooms). A set off the list cannot be "
         "recognised, so recall@k bounds the cell's accuracy. Per variant whose list lost a set, per test condition:"),
        markdown(pd.DataFrame(lines)),
    ])
