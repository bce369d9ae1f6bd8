"""The files of a tuning study: ``trials.csv`` (every trial) and ``report.md`` (what was chosen).

The report states the config, the tuning seeds, the data (the ``[dataset]`` table, so the tuning
rooms and the test condition are named), the sampler and the budget; per method, the searched
space with the default and the best value of each parameter, and the accuracy trial by trial with
the best so far (accuracy vs trials). Floats are shown to 4 significant
digits; ``trials.csv`` holds them exactly.
"""

from __future__ import annotations

import csv
import io
import json
from importlib.metadata import version
from pathlib import Path
from typing import Any, Sequence

from gslbench.datasets.safe_io import write_text

from gslbench.benchmark.harness.config import BenchmarkConfig
from gslbench.benchmark.tuning.space import describe
from gslbench.benchmark.tuning.study import SAMPLER, MethodStudy

TRIALS_CSV = "trials.csv"
REPORT_MD = "report.md"
TRIAL_COLUMNS = ("method", "label", "trial", "origin", "state", "accuracy", "params", "accuracy_per_seed", "error",
                 "training_failures")


def _name(study: MethodStudy) -> str:
    return study.entry.label or study.entry.name


def _pct(value: float | None) -> str:
    return "failed" if value is None else f"{100 * value:.2f} %"


def _value(value: Any) -> str:
    """A parameter value for the tables: floats to 4 significant digits (``trials.csv`` has them exactly)."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return json.dumps(value)


def _params(params: dict[str, Any]) -> str:
    return ", ".join(f"{k}={_value(v)}" for k, v in sorted(params.items()))


def trials_csv(studies: Sequence[MethodStudy]) -> str:
    """Every trial of every method, one row each (:data:`TRIAL_COLUMNS`)."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(TRIAL_COLUMNS)
    for study in studies:
        for t in study.trials:
            writer.writerow([
                study.entry.name, _name(study), t.number, t.origin, "ok" if t.value is not None else "failed",
                "" if t.value is None else repr(t.value), json.dumps(t.params, sort_keys=True),
                json.dumps({str(s): a for s, a in sorted(t.per_seed.items())}), t.error or "", t.training_failures,
            ])
    return text.getvalue()


def report_markdown(config: BenchmarkConfig, studies: Sequence[MethodStudy], budget: int, commit: str | None) -> str:
    """The tuning report (module docstring)."""
    dataset = config.to_dict()["dataset"]
    lines = [
        f"# Tuning: {config.title or config.path.name}", "",
        f"Made by `gslbench tune {config.path} --budget {budget}` at git commit `{commit or 'n/a'}`.", "",
        f"**Rule (the same for every method):** {budget} trials per method, each the mean `test` accuracy over the "
        f"tuning seeds {', '.join(map(str, config.seeds))} (validation sets drawn from those seeds at the config's test "
        f"condition; no reported seed). Trial 0 is the method's default (when it lies inside the searched space); the "
        f"others are proposed by `{SAMPLER}` (Optuna {version('optuna')}; at random for its first 10 trials), seeded per "
        "method and trial. A failed trial counts against the budget. "
        "The best: the highest accuracy, ties to the earliest trial (the default first); a trial with a training "
        "failure (a cell within 5 points of chance, `benchmark/report/training_failure.py`) is named so and is never the best.", "",
        f"Data (`[dataset]`, the tuning rooms and the test condition): `{json.dumps(dataset, sort_keys=True)}`", "",
    ]
    if config.description:
        lines += [config.description.strip(), ""]
    lines += ["| method | trials | failed | default | best | best trial | chosen |", "|---|---|---|---|---|---|---|"]
    for study in studies:
        best, default = study.best, study.default
        failed = sum(t.value is None for t in study.trials)
        lines.append(
            f"| {_name(study)} | {len(study.trials)} | {failed} | {_pct(default.value) if default else 'outside the space'} "
            f"| {_pct(best.value) if best else 'every trial failed'} | {best.number if best else '—'} "
            f"| {_params(best.params) if best else '—'} |")
    for study in studies:
        lines += ["", *_method_section(study)]
    return "\n".join(lines) + "\n"


def _method_section(study: MethodStudy) -> list[str]:
    best, default = study.best, study.default
    fixed = _params({k: v[0] for k, v in study.entry.params.items()})
    lines = [f"## {_name(study)}", "", f"Fixed by the config: {fixed or 'nothing'}.", "",
             "| parameter | searched | default | best |", "|---|---|---|---|"]
    for name, dim in sorted(study.space.items()):
        lines.append(f"| `{name}` | {describe(dim)} | {_value(default.params[name]) if default else '—'} "
                     f"| {_value(best.params[name]) if best else '—'} |")
    lines += ["", "| trial | origin | parameters | accuracy | best so far |", "|---|---|---|---|---|"]
    running: float | None = None
    for t in study.trials:
        if t.value is not None and not t.training_failures and (running is None or t.value > running):
            running = t.value
        shown = _pct(t.value) + (f" ({t.error})" if t.error else "")
        if t.training_failures:
            shown = f"training failure in {t.training_failures} cell(s) ({shown})"
        lines.append(f"| {t.number} | {t.origin} | {_params(t.params)} | {shown} | {_pct(running) if running is not None else '—'} |")
    return lines


def write_tuning_files(out: Path, config: BenchmarkConfig, studies: Sequence[MethodStudy], budget: int,
                       commit: str | None) -> tuple[Path, Path]:
    """Write ``OUT/trials.csv`` and ``OUT/report.md`` through the safe write layer; return their paths."""
    trials = write_text(out / TRIALS_CSV, trials_csv(studies), out)
    report = write_text(out / REPORT_MD, report_markdown(config, studies, budget, commit), out)
    return trials, report
