"""``gslbench report DIR``: the markdown report of a results directory, with PNG figures.

The report reads ``DIR/results.sqlite`` and writes ``DIR/report.md`` (or ``--out``) and its
figures into ``DIR/figures/``. It is a list of section functions, :data:`SECTIONS`, each
``(ctx) -> markdown | None``: a section returns ``None`` (and is left out) when the data for it are
absent, so that new studies add a function to the list. The seed paper's own sections
(:mod:`gslbench.benchmark.report.paper`) and the scale section (:mod:`gslbench.benchmark.report.scale`) join
them only when the run's ``[report]`` table asks.
The output depends on the database only: the same database gives the same markdown and the
same PNG bytes.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from gslbench.benchmark.report import buildings as buildings
from gslbench.benchmark.report import floor_plan as floor_plan
from gslbench.benchmark.report import paper as paper
from gslbench.benchmark.report import scale as scale
from gslbench.benchmark.report import sections as sections
from gslbench.benchmark.report import studies as studies
from gslbench.benchmark.report import shortlist as shortlist
from gslbench.benchmark.report import tours as tours
from gslbench.benchmark.report.context import ReportContext, Section
from gslbench.benchmark.report.data import load_report_data
from gslbench.benchmark.report.gallery import samples
from gslbench.datasets.errors import InputError
from gslbench.benchmark.report.per_room import per_room
from gslbench.datasets.safe_io import safe_mkdir, write_text

#: the file names the report may have: it is markdown, whatever the name says
REPORT_SUFFIXES = (".md",)

#: Every section by name: ``[report] sections = [...]`` chooses and orders them.
REGISTRY: dict[str, Section] = {
    "headline": sections.headline,
    "summary": sections.summary,
    "floor_plan": floor_plan.floor_plan,
    "robustness": sections.robustness,
    "buildings": buildings.buildings,
    "tours": tours.tours,
    "shortlist": shortlist.shortlist,
    "disorientation": studies.disorientation,
    "furniture": studies.furniture,
    "unknown_room": studies.unknown_room,
    "cost": sections.cost,
    "confusion": sections.confusion,
    "per_room": per_room,
    "gallery": samples,
    "missing_failed": sections.missing_failed,
    "run_facts": sections.run_facts,
    # optional modules, in the default order only when their [report] flag asks
    "paper_vs_measured": paper.paper_vs_measured,
    "figure12": paper.figure12,
    "ocr_comparison": paper.ocr_comparison,
    "scale": scale.scale,
}
#: The report's sections without a ``sections`` list, in order (the paper's join after the summary
#: and after the studies).
SECTIONS: list[Section] = [REGISTRY[name] for name in (
    "headline", "summary", "floor_plan", "robustness", "buildings", "tours", "disorientation", "furniture", "unknown_room",
    "shortlist", "cost", "confusion", "per_room", "gallery", "missing_failed", "run_facts")]


def check_section_names(names: list[str] | tuple[str, ...] | None, where: str) -> None:
    """Refuse, in one line, a ``[report] sections`` name that is not a registered section.

    Raises
    ------
    InputError
        Naming ``where``, the name and the registered names.
    """
    for name in names or ():
        if name not in REGISTRY:
            raise InputError(f"{where}.sections: {name!r} is not a report section; choose from {', '.join(REGISTRY)}")


def report_sections(options: dict) -> tuple[list[Section], list[Section]]:
    """The sections of a run whose ``[report]`` table is ``options``, and its extra headline lines:
    the ``sections`` list's, in its order, or the default sections with the optional modules the
    flags ask for."""
    headline, early, late = paper.sections_for(options)
    if options.get("sections"):
        check_section_names(options["sections"], "[report]")
        return [REGISTRY[name] for name in options["sections"]], headline
    if options.get("scale"):  # issue 15: accuracy and cost vs the number of classes
        early = [*early, scale.scale]
    after_summary = SECTIONS.index(sections.summary) + 1
    before_cost = SECTIONS.index(sections.cost)
    return (SECTIONS[:after_summary] + early + SECTIONS[after_summary:before_cost] + late + SECTIONS[before_cost:],
            headline)


def anchor(title: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", title.strip().lower()).replace(" ", "-")


def render(ctx: ReportContext, name: str) -> str:
    """The whole report: title (the config's, else ``name``), description, contents, then every section with data."""
    title = ctx.data.config.get("title") or name
    description = ctx.data.config.get("description") or ""
    chosen, ctx.headline_lines = report_sections(ctx.data.config.get("report", {}))
    parts = [text.strip() for text in (section(ctx) for section in chosen) if text]
    headings = [p.splitlines()[0].removeprefix("## ") for p in parts]
    contents = " · ".join(f"[{h}](#{anchor(h)})" for h in headings)
    head = [f"# gslbench report: {title}", *([description] if description else []), f"Contents: {contents}"]
    return "\n\n".join([*head, *parts]) + "\n"


def write_report(results_dir: Path, out: Path | None = None, config_dir: Path | None = None) -> Path:
    """Write the markdown report of a results directory and its figures; return the report's path.

    Parameters
    ----------
    results_dir : Path
        A ``gslbench run --out`` directory holding ``results.sqlite``.
    out : Path, optional
        The report file (default ``results_dir/report.md``). Figures always go to
        ``results_dir/figures/``, linked relative to the report.
    config_dir : Path, optional
        For a committed report folder (no store): the folder its config file was in when it ran,
        against which the printed config's relative paths are resolved (default ``results_dir``).

    Raises
    ------
    InputError
        If ``results_dir`` holds no results database, ``out`` does not end in ``.md``, or a
        folder on the way is a symbolic link.
    """
    results_dir = Path(results_dir)
    root = results_dir if out is None else Path(out).parent  # the folder the report may be written in
    out = Path(out) if out is not None else results_dir / "report.md"
    if out.suffix.lower() not in REPORT_SUFFIXES:
        raise InputError(f"--out {out}: gslbench report writes markdown only; give a path ending in .md "
                         "(convert it afterwards, e.g. with pandoc, for other formats)")
    data = load_report_data(results_dir, config_dir)
    figures_dir = results_dir / "figures"
    safe_mkdir(out.parent, root)
    link = Path(os.path.relpath(figures_dir.resolve(), out.parent.resolve())).as_posix()
    ctx = ReportContext(data=data, figures_dir=figures_dir, figures_link=link)
    write_text(out, render(ctx, results_dir.resolve().name), root)  # a link at report.md is replaced, never followed
    return out
