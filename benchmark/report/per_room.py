"""Report section: accuracy per class (per room; per digit on the digits) of each method's best
variant, over seeds. The class noun is the data source's (:attr:`DataSource.class_noun`)."""

from __future__ import annotations

import pandas as pd

from gslbench.benchmark.report import result_tables as rt
from gslbench.benchmark.report import tables
from gslbench.benchmark.report.context import ReportContext


def per_room(ctx: ReportContext) -> str | None:
    """Rows = classes (rooms, label order), a column per method's best variant: accuracy ± CI over
    seeds on the main test sets; ``None`` when no row stores its labels."""
    noun = ctx.data.source.class_noun
    rows = []
    for _, b in ctx.best.iterrows():
        for r in rt.room_accuracy(ctx.data.results, b["method"], b["params"]).to_dict("records"):
            rows.append({"results": "", "method": b["method"], "variant": b["variant"], **r})
    if not rows:
        return None
    frame = pd.DataFrame(rows, columns=rt.GROUP_COLUMNS)
    sets = ", ".join(sorted({str(n) for n in frame["sets"]}, key=int))
    wide = rt.group_table(frame, "md", several=False, group=noun)
    return "\n".join([
        f"## Accuracy per {noun}", "",
        f"Each method's best variant on the main test sets: per {noun}, the share of that {noun}'s "
        f"test sets recognised, mean ± 95 % CI over seeds (test sets per {noun} over all seeds: {sets}). "
        "The same table for any results folder: `gslbench table DIR --by room`.", "",
        tables.markdown(wide.map(tables.cell_text)),
    ])
