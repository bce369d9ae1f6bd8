"""``gslbench leaderboard [REPORTS] [--out FILE]``: ``reports/README.md``, a leaderboard across
every report folder: the best variant of each study and the best of another method (the
runner-up), linked to its report.

A study is a folder under REPORTS (at any depth, ``tuning/`` left out) holding a ``report.md`` and its results (``results.csv``, or
``results.sqlite``; :func:`gslbench.benchmark.harness.results_reader.read_results`). Its title is
the report's title; its commit is the one the report's run facts name. "Best" is the highest
mean accuracy on the main test sets (ties: fewer connections), the same ranking as the report's
headline; a study's own measure (rejection of an unknown room, accuracy at 180° of heading
error) is in its report. Methods that know the floor plan are never best nor runner-up: their
best variant has a column of its own. The output depends on the folders' files only: the same reports give
the same page, byte for byte.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pandas as pd
from tabulate import tabulate

from gslbench.datasets.errors import InputError
from gslbench.datasets.safe_io import write_text

from gslbench.benchmark.harness.results_reader import read_results

from gslbench.benchmark.report.training_failure import mark_training_failures
from gslbench.benchmark.report import result_tables as rt
from gslbench.benchmark.report.regimes import knows_floor_plan

TITLE_PREFIX = "# gslbench report: "
COMMIT = re.compile(r"git commit `([^`]+)`")
LEADERBOARD_NAME = "README.md"


def _report_facts(report: Path) -> tuple[str, str]:
    """The report's title and the commit its run facts name (``"n/a"`` when absent)."""
    text = report.read_text(encoding="utf-8")
    first = text.splitlines()[0] if text else ""
    title = first.removeprefix(TITLE_PREFIX) if first.startswith(TITLE_PREFIX) else report.parent.name
    commit = COMMIT.search(text)
    return title, commit.group(1) if commit else "n/a"


def _acc(row: dict) -> str:
    """A variant's accuracy with its interval (Student-t over seeds; Wilson over the sets of a single result)."""
    return rt.accuracy(row["accuracy_pct"], row["accuracy_ci"], "md", row["ci_low"], row["ci_high"], row["ci_kind"])


def _seeds(row: dict) -> str:
    seeds, datasets = int(row["seeds"]), int(row["datasets"])
    return f"{seeds}" if datasets == seeds else f"{seeds} × {datasets // seeds} datasets" if datasets % seeds == 0 \
        else f"{seeds} ({datasets} datasets)"


def _ranked(folder: Path) -> list[dict]:
    """The folder's variants, most accurate first (ties: fewer connections, then label)."""
    table = rt.by_method({folder.name: mark_training_failures(read_results(folder))})
    table = table[table["accuracy_pct"].notna()]
    rows = table.to_dict("records")
    rows.sort(key=lambda r: (-r["accuracy_pct"], math.inf if pd.isna(r["connections"]) else r["connections"],
                             r["variant"]))
    return rows


#: the folder of tuning runs (scored on validation splits of the tuning seeds: never ranked)
TUNING = "tuning"


def studies(reports: Path) -> list[Path]:
    """The folders under ``reports`` (at any depth, ``tuning/`` left out) that hold a report and its
    results, in path order."""
    reports = Path(reports)
    found = (p.parent for p in reports.rglob("report.md"))
    return sorted(p for p in found if p != reports and p.relative_to(reports).parts[0] != TUNING
                  and ((p / "results.csv").is_file() or (p / "results.sqlite").is_file()))


def leaderboard(reports: Path) -> str:
    """The leaderboard page (markdown) of the report folders under ``reports``.

    Raises
    ------
    InputError
        If ``reports`` is not a folder or holds no report folder.
    """
    reports = Path(reports)
    if not reports.is_dir():
        raise InputError(f"{reports}: not a folder; give the folder that holds the report folders (e.g. reports)")
    folders = studies(reports)
    if not folders:
        raise InputError(f"{reports}: no subfolder with report.md and results.csv; run `gslbench run CONFIG --out "
                         f"{reports}/NAME` first")
    rows = []
    for folder in folders:
        name = folder.relative_to(reports).as_posix()
        title, commit = _report_facts(folder / "report.md")
        everything = _ranked(folder)
        # methods that know the floor plan are another information regime (issue 16): never ranked
        knows = {m: knows_floor_plan(m) for m in {r["method"] for r in everything}}
        plan = [r for r in everything if knows[r["method"]]]
        ranked = [r for r in everything if not knows[r["method"]]] or everything
        best = ranked[0] if ranked else None
        second = next((r for r in ranked if best and r["method"] != best["method"]), None)
        reference = plan[0] if plan and ranked is not everything else None
        rows.append({
            "study": f"[{name}]({name}/report.md)",
            "what": title,
            "best": f"**{best['variant']}**" if best else "none succeeded",
            "accuracy %": _acc(best) if best else "",
            "seeds": _seeds(best) if best else "",
            "test sets": str(best["sets"]) if best else "",
            "runner-up (another method)": f"{second['variant']} ({_acc(second)})" if second else "–",
            "with the floor plan (not ranked)": f"{reference['variant']} ({_acc(reference)})" if reference else "–",
            "variants": str(len(everything)),
            "commit": f"`{commit[:12]}{'-dirty' if commit.endswith('-dirty') else ''}`" if commit != "n/a" else "n/a",
        })
    table = tabulate([list(r.values()) for r in rows], headers=list(rows[0]), tablefmt="github", disable_numparse=True)
    return "\n".join([
        "# Leaderboard of the committed reports", "",
        "Generated by `gslbench leaderboard reports` from each report folder's `results.csv` and `report.md`; "
        "do not edit by hand. Best = the highest mean accuracy on the study's main test sets (± the 95 % Student-t "
        "CI over seeds, or over the datasets of a seed; `[low–high]`: a single result, one seed and one dataset, "
        "with the 95 % Wilson interval over its test sets; ties: fewer connections); seeds: distinct seeds (× the "
        "source's datasets per seed); a study's own measure (e.g. rejecting the unknown room) is in "
        "its report. Methods that know the floor plan (e.g. `mcl`) are another information regime: never best "
        "nor runner-up, their best variant is in its own column. Commit: the one each report was made at.", "",
        table, "",
    ])


def leaderboard_command(reports: Path, out: Path | None = None) -> int:
    """Write the leaderboard to ``out`` (default ``reports/README.md``) and print its path; return 0."""
    out = Path(out) if out is not None else Path(reports) / LEADERBOARD_NAME
    if out.suffix.lower() != ".md":
        raise InputError(f"--out {out}: the leaderboard is markdown; give a path ending in .md")
    text = leaderboard(reports)
    write_text(out, text, out.parent)  # atomic; a link at the target is replaced, never followed
    print(out)
    return 0
