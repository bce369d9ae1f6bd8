"""``gslbench tune CONFIG --budget N --out DIR``: the same seeded search, with the same number of
trials, for every ``[[method]]`` of a tuning config (issue 26; the rule in
:mod:`gslbench.benchmark.tuning.study`).

The config is an ordinary benchmark config on tuning seeds (:mod:`gslbench.benchmark.tuning.rules`);
each trial's cells go through the harness into ``DIR/results.sqlite`` as ``gslbench run``'s do, so a
stopped study resumes with the same command. Writes ``DIR/results.csv``, ``DIR/trials.csv`` and
``DIR/report.md``.
"""

from __future__ import annotations

import signal
import sys
import time
from contextlib import ExitStack
from pathlib import Path

from gslbench.datasets.bounds import bounded
from gslbench.datasets.errors import InputError
from gslbench.datasets.safe_io import check_inside, safe_mkdir

from gslbench.benchmark.cli.run_command import (
    check_same_config, effective_execution, generate_missing, plan_cells, record_run, run_planned,
)
from gslbench.benchmark.harness.backends import backend_name
from gslbench.benchmark.harness.config import BenchmarkConfig, Execution, load_config
from gslbench.benchmark.harness.lock import out_lock
from gslbench.benchmark.harness.logs import RunLogs
from gslbench.benchmark.harness.matrix import Cell, expand
from gslbench.benchmark.harness.preflight import check_datasets
from gslbench.benchmark.harness.provenance import git_commit
from gslbench.benchmark.harness.runner import needed_sources
from gslbench.benchmark.harness.signals import stop_on_signals, stopped_signal
from gslbench.benchmark.harness.store import CSV_NAME, DB_NAME, ResultStore
from gslbench.benchmark.tuning.report import REPORT_MD, TRIALS_CSV, write_tuning_files
from gslbench.benchmark.tuning.rules import check_tuning_config
from gslbench.benchmark.tuning.study import tune_entry

#: the largest budget accepted (a typo such as 10000 would run for days)
MAX_BUDGET = 1000


def _say(message: str) -> None:
    print(f"gslbench tune: {message}", file=sys.stderr, flush=True)


def tune_command(config: Path, out: Path, budget: int, *, jobs: int | None = None, force: bool = False,
                 quiet: bool = False, wait: float = 0.0) -> int:
    """Tune every method of ``config`` with ``budget`` trials each, into ``out``.

    Parameters
    ----------
    config : Path
        A tuning config: tuning seeds only, every ``[[method]]`` parameter one value, no
        ``[robustness]`` (:func:`~gslbench.benchmark.tuning.rules.check_tuning_config`).
    out : Path
        Output directory: ``results.sqlite`` (every trial's cells), ``results.csv``,
        ``trials.csv``, ``report.md``, ``cache/``.
    budget : int
        Trials per method (1 to :data:`MAX_BUDGET`), the same for each.
    jobs : int, optional
        Local workers for a trial's cells (overrides ``[execution].jobs``).
    force : bool
        Accept an OUT that holds results of another config (its rows are kept).
    quiet : bool
        Log lines instead of progress bars.
    wait : float
        Seconds to wait for another run holding OUT's lock.

    Returns
    -------
    int
        0; 1 if a trial failed (a cell failed or was skipped: its row says why; a rerun retries a
        failed one); 128 + the signal
        number if stopped (every finished cell is saved; rerun the same command to resume).

    Raises
    ------
    InputError
        A config ``gslbench tune`` must not run (a reported seed, a list of values, ...), a
        budget out of range, OUT in use or holding another config.
    """
    started = time.perf_counter()
    if isinstance(budget, bool) or not isinstance(budget, int) or not 1 <= budget <= MAX_BUDGET:
        raise InputError(f"--budget {budget!r}: must be an integer from 1 to {MAX_BUDGET} (trials per method)")
    wait = bounded(wait, "--wait", "wait")
    cfg = load_config(config)
    check_tuning_config(cfg)
    execution = effective_execution(cfg, jobs, None)
    if execution.backend == "dask":
        raise InputError(f"{cfg.path}: [execution] backend = \"dask\": gslbench tune runs its trials on local workers; "
                         "set backend = \"loky\" (or remove [execution])")
    cells = expand(cfg)
    check_datasets(needed_sources(cells, None), execution.jobs, str(cfg.path))
    out = Path(out).resolve()
    try:
        with stop_on_signals():
            return _tune(cfg, cells, budget, execution, out, force, quiet, wait, started)
    except (KeyboardInterrupt, SystemError) as exc:
        signum = stopped_signal(exc)
        if signum is None:
            raise
        _say(f"stopped by {signal.Signals(signum).name}: every finished trial's cells are saved in {out / DB_NAME}; "
             "rerun the same command to resume")
        return 128 + signum


def _tune(cfg: BenchmarkConfig, cells: list[Cell], budget: int, execution: Execution, out: Path, force: bool, quiet: bool,
          wait: float, started: float) -> int:
    backend = backend_name(execution.backend, execution.jobs)
    with ExitStack() as stack:
        out.mkdir(parents=True, exist_ok=True)
        stack.enter_context(out_lock(out, wait))
        cache = safe_mkdir(out / "cache", out)
        for name in (TRIALS_CSV, REPORT_MD, CSV_NAME):
            check_inside(out / name, out)
        store = stack.enter_context(ResultStore(out))
        check_same_config(store, cfg, out, force)
        run_id = record_run(store, cfg, cells, execution, backend)
        logs = RunLogs(out, run_id)
        commit = git_commit()
        logs.line(f"start: gslbench tune {cfg.path} --budget {budget} into {out}, git commit {commit or 'n/a'}")
        counts = {"failed": 0, "run": 0, "done": 0}

        def run_cells(trial_cfg: BenchmarkConfig, trial_cells: list[Cell]) -> None:
            plan = plan_cells(store, trial_cfg, trial_cells, run_id, logs)
            counts["done"] += plan.n_done
            counts["run"] += len(plan.to_run)
            generate_missing(trial_cfg, plan.to_run, cache, execution, quiet, None)
            counts["failed"] += run_planned(store, plan, len(trial_cells), cache, execution, run_id, quiet, logs)

        studies = []
        try:
            for entry in cfg.methods:
                study = tune_entry(cfg, entry, budget, store, run_cells)
                studies.append(study)
                best = study.best
                _say(f"{entry.label or entry.name}: {len(study.trials)} trials; "
                     + ("every trial failed" if best is None else
                        f"best trial {best.number}, accuracy {100 * best.value:.2f} %, {best.params}"))
        finally:
            store.export_csv(out / CSV_NAME)
        store.finish_run(run_id, time.perf_counter() - started)
        trials, report = write_tuning_files(out, cfg, studies, budget, commit)
        failed_trials = sum(t.value is None for s in studies for t in s.trials)
        summary = (f"{sum(len(s.trials) for s in studies)} trials ({failed_trials} failed): {counts['run']} cells run, "
                   f"{counts['done']} already done in {out / DB_NAME}, {counts['failed']} failed")
        logs.line(f"finished: {summary}")
    _say(summary)
    _say(f"trials: {trials}; report: {report}")
    return 1 if failed_trials else 0
