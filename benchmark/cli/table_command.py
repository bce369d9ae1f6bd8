"""``gslbench table DIR... [--by method|room|condition] [--format md|csv|latex] [--vs BEST]``: results as a table.

Reads one or several OUT folders or committed report folders
(:func:`gslbench.benchmark.harness.results_reader.read_results`) and prints, on stdout:

- ``--by method`` (default): one row per variant, most accurate first (ties: the cheaper query):
  seeds (× datasets per seed), test sets, accuracy with its 95 % interval (Student-t over seeds;
  a single result: Wilson over its test sets, ``[low–high]``), the largest connection count,
  preprocessing and prediction ms per set, total ms per query (their sum), training s;
  ``--vs BEST`` adds the exact McNemar test of each variant against BEST on the same test sets
  (BEST: ``best``, a variant label or a method name, its best variant): the sets on which they
  differ (BEST right / this variant right) and the two-sided p-value;
- ``--by room``: rows = rooms, one column per method's best variant (``--variants all``: every
  variant), accuracy ± CI over seeds;
- ``--by condition``: rows = test conditions (``test``, then each robustness point), the same columns.

``md`` is a GitHub markdown table, ``latex`` a booktabs ``tabular`` (``\\pm``), ``csv`` the long
form with the numbers in their own columns (``accuracy_pct``, ``accuracy_ci``: NaN with one seed),
for a spreadsheet or a paper's plotting script. With several folders every column or row names
its folder.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import pandas as pd
from tabulate import tabulate

from gslbench.datasets.errors import InputError

from gslbench.benchmark.harness.results_reader import read_results

from gslbench.benchmark.report.training_failure import mark_training_failures
from gslbench.benchmark.report import result_tables as rt
from gslbench.benchmark.report.paired import p_text
from gslbench.benchmark.report.result_tables import accuracy, group_table, tex_escape, text_cell
from gslbench.benchmark.report.tables import cell_text, md_text


def _number(x: float, digits: int) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:,.{digits}f}"


def latex(frame: pd.DataFrame, align: str) -> str:
    """A booktabs ``tabular`` of a frame of already formatted cells (header escaped)."""
    header = " & ".join(tex_escape(c) for c in frame.columns) + r" \\"
    body = [" & ".join(str(v) for v in row) + r" \\" for row in frame.itertuples(index=False)]
    return "\n".join([rf"\begin{{tabular}}{{{align}}}", r"\toprule", header, r"\midrule", *body,
                      r"\bottomrule", r"\end{tabular}"])


def _seeds(seeds: int, datasets: int) -> str:
    return f"{seeds}" if datasets == seeds else f"{seeds} × {datasets // seeds}" if datasets % seeds == 0 \
        else f"{seeds} ({datasets} datasets)"


def _versus_cell(row: pd.Series) -> str:
    if pd.isna(row.get("vs")):
        return "—"
    if not row["paired_sets"]:
        return "no common sets"
    return (f"{int(row['differ'])} of {int(row['paired_sets'])} ({int(row['only_vs'])} / {int(row['only_variant'])}), "
            f"{p_text(row['p_value'])}")


def method_table(frame: pd.DataFrame, fmt: str, several: bool) -> pd.DataFrame:
    """The ``--by method`` frame as formatted cells."""
    out = pd.DataFrame({
        **({"results": [text_cell(r, fmt) for r in frame["results"]]} if several else {}),
        "variant": [text_cell(v, fmt) for v in frame["variant"]],
        "seeds": [_seeds(s, d) for s, d in zip(frame["seeds"], frame["datasets"])],
        "test sets": frame["sets"].astype(str),
        "accuracy % (95 % interval)": [accuracy(m, c, fmt, lo, hi, k) for m, c, lo, hi, k in zip(
            frame["accuracy_pct"], frame["accuracy_ci"], frame["ci_low"], frame["ci_high"], frame["ci_kind"])],
        "connections": [_number(c, 0) for c in frame["connections"]],
        "prep. ms/set": [_number(x, 2) for x in frame["prepare_ms_per_set"]],
        "predict ms/set": [_number(x, 2) for x in frame["predict_ms_per_set"]],
        "total ms/query": [_number(x, 2) for x in frame["total_ms_per_query"]],
        "train s": [_number(x, 2) for x in frame["train_s"]],
    })
    if "vs" in frame:
        names = sorted(set(frame["vs"].dropna()))
        title = f"vs {names[0]}" if len(names) == 1 else "vs the named variant"
        out[f"{title}: sets differing (it / this), McNemar"] = [text_cell(_versus_cell(r), fmt)
                                                                for _, r in frame.iterrows()]
    if (frame["not_ok"] > 0).any():
        out["failed/skipped"] = frame["not_ok"].astype(str)
    return out


def render(frame: pd.DataFrame, by: str, fmt: str, several: bool) -> str:
    """The table of :func:`frames_table` in ``fmt``."""
    if fmt == "csv":
        out = frame.rename(columns={"group": by}) if by != "method" else frame
        return out.to_csv(index=False, lineterminator="\n").rstrip("\n")
    cells = method_table(frame, fmt, several) if by == "method" else group_table(frame, fmt, several, by)
    if fmt == "latex":
        text_columns = (2 if several else 1) if by == "method" else 1  # names left, numbers right
        return latex(cells, "l" * text_columns + "r" * (cells.shape[1] - text_columns))
    # a room, building or label with `|`, a newline or HTML stays one cell of text; the paired-test
    # column is the table's own figures ("p < 0.001"), kept readable in a terminal
    ours = [c for c in cells.columns if str(c).startswith("vs ")]
    cells = cells.apply(lambda col: col.map(cell_text if col.name in ours else md_text))
    cells.columns = [md_text(c) for c in cells.columns]
    return tabulate(cells, headers="keys", tablefmt="github", showindex=False, disable_numparse=True)


def frames_table(frames: dict[str, pd.DataFrame], by: str, variants: str) -> pd.DataFrame:
    """The long table of ``by`` over the results frames."""
    if by == "method":
        return rt.by_method(frames)
    if by == "room":
        return rt.by_room(frames, variants)
    return rt.by_condition(frames, variants)


def with_versus(frames: dict[str, pd.DataFrame], frame: pd.DataFrame, vs: str) -> pd.DataFrame:
    """The ``--by method`` frame with the paired test against ``vs`` (:func:`rt.versus`) joined on.

    Raises
    ------
    InputError
        When ``vs`` names no variant or method in any folder.
    """
    tests = rt.versus(frames, frame, vs)
    named = [rt.resolve_variant(frame[frame["results"] == f], vs) for f in frames]
    if all(n is None for n in named):
        choices = ", ".join(["best", *dict.fromkeys(frame["method"])])
        raise InputError(f"table --vs {vs}: no such variant or method in the results; give one of {choices}, "
                         "or a variant label from the table")
    return frame.merge(tests.drop(columns="method"), on=["results", "variant"], how="left")


def table_command(dirs: Sequence[Path], by: str = "method", fmt: str = "md", variants: str = "best",
                  vs: str | None = None) -> int:
    """Print the table of ``dirs``' results; return 0.

    Raises
    ------
    InputError
        A folder without results, two folders with the same name, a table with no row, ``--vs``
        with another ``--by`` than method, or ``--vs`` naming nothing.
    """
    if vs is not None and by != "method":
        raise InputError(f"table --vs {vs}: the paired test is a column of --by method; drop --by {by}")
    names = [str(d) for d in dirs]
    if len(set(names)) != len(names):
        raise InputError(f"table: {names}: a folder is named twice; give each once")
    frames = {name: mark_training_failures(read_results(Path(name))) for name in names}
    frame = frames_table(frames, by, variants)
    if frame.empty:
        raise InputError(f"table: no successful {'rows with stored labels' if by == 'room' else 'rows'} in "
                         f"{', '.join(names)}; run the config first (failed and skipped cells have no accuracy)")
    if vs is not None:
        frame = with_versus(frames, frame, vs)
    print(render(frame, by, fmt, several=len(names) > 1))
    return 0
