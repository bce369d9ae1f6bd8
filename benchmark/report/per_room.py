"""Report section: accuracy per room (per class) of each method's best variant, over seeds."""

from __future__ import annotations

import pandas as pd

from gslbench.benchmark.report import result_tables as rt
from gslbench.benchmark.report import tables
from gslbench.benchmark.report.context import ReportContext


def per_room(ctx: ReportContext) -> str | None:
    """Rows = rooms (classes, label order), a column per method's best variant: accuracy ± CI over
    seeds on the main test sets; ``None`` when no row stores its labels."""
    rows = []
    for _, b in ctx.best.iterrows():
        for r in rt.room_accuracy(ctx.data.results, b["method"], b["params"]).to_dict("records"):
            rows.append({"results": "", "method": b["method"], "variant": b["variant"], **r})
    if not rows:
        return None
    frame = pd.DataFrame(rows, columns=rt.GROUP_COLUMNS)
    sets = ", ".join(sorted({str(n) for n in frame["sets"]}, key=int))
    wide = rt.group_table(frame, "md", several=False, group="room")
    return "\n".join([
        "## Accuracy per room", "",
        f"Each method's best variant on the main test sets: per room (per class), the share of that room's "
        f"test sets recognised, mean ± 95 % CI over seeds (test sets per room over all seeds: {sets}). "
        "The same table for any results folder: `gslbench table DIR --by room`.", "",
        tables.markdown(wide.map(tables.cell_text)),
    ])
