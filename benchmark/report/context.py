"""What every report section sees: the data, its aggregates, and where figures go."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from gslbench.benchmark.report import data as rd
from gslbench.benchmark.report.figures import method_colors
from gslbench.datasets.safe_io import safe_mkdir

#: a report section: ``(ctx) -> markdown | None`` (``None``: no data for it, left out)
Section = Callable[["ReportContext"], "str | None"]


@dataclass
class ReportContext:
    """The input of a section function ``(ctx) -> markdown | None``.

    Attributes
    ----------
    data : ReportData
        The database's frames.
    figures_dir : Path
        Where figures are written (``DIR/figures``).
    figures_link : str
        The same folder relative to the report file, as the markdown links it.
    headline_lines : list of Section
        Extra headline lines (e.g. the paper's), each ``(ctx) -> "- ..." | None``.
    """

    data: rd.ReportData
    figures_dir: Path
    figures_link: str
    headline_lines: list[Section] = field(default_factory=list)
    _figures: list[str] = field(default_factory=list, init=False)

    @functools.cached_property
    def table(self) -> pd.DataFrame:
        """Per-variant summary (:func:`gslbench.benchmark.report.data.summary`)."""
        return rd.summary(self.data)

    @functools.cached_property
    def best(self) -> pd.DataFrame:
        """The best variant of each method, in method order."""
        return rd.best_variants(self.table)

    @functools.cached_property
    def ranked(self) -> pd.DataFrame:
        """Every variant, most accurate first (ties: fewest connections, then label)."""
        return self.table.assign(_c=self.table["connections_max"].fillna(np.inf)).sort_values(
            ["accuracy_pct", "_c", "variant"], ascending=[False, True, True], kind="stable").drop(columns="_c")

    @functools.cached_property
    def colors(self) -> dict[str, str]:
        """A fixed colour per method (method order)."""
        return method_colors(self.data.method_order())

    @functools.cached_property
    def curves(self) -> pd.DataFrame:
        """Robustness curves of each method's best variant."""
        return rd.robustness(self.data, self.best)

    @functools.cached_property
    def costs(self) -> pd.DataFrame:
        """Accuracy points each corruption axis costs (:func:`gslbench.benchmark.report.data.axis_costs`)."""
        return rd.axis_costs(self.curves, rd.test_levels(self.data))

    def figure(self, name: str, caption: str, draw: Callable[[Path], None]) -> str:
        """Draw a figure into ``figures_dir/name`` and return its markdown: the image and a numbered caption."""
        safe_mkdir(self.figures_dir, self.figures_dir.parent)  # a link at OUT/figures is refused
        draw(self.figures_dir / name)
        self._figures.append(name)
        return f"![{caption}]({self.figures_link}/{name})\n\n*Figure {len(self._figures)}. {caption}*"

    def n_test(self, method: str, params: str) -> int | None:
        """The number of test sets of a variant's main rows (``None`` if they differ or are unknown)."""
        t = self.data.ok_test
        values = set(t.loc[(t["method"] == method) & (t["params"] == params), "n_test"].dropna().astype(int))
        return values.pop() if len(values) == 1 else None


def fmt_value(x: float) -> str:
    """A corruption value without trailing zeros (``18``, ``0.15``)."""
    return "n/a" if x is None or math.isnan(x) else f"{x:g}"
