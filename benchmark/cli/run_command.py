"""``gslbench run CONFIG --out DIR``: run a benchmark config, resumably, and write its report.

Steps: validate the config; refuse a changed config in an existing OUT (unless ``force``: the
new run is recorded and the old rows stay beside the new ones); expand the matrix; skip the
cells already complete in ``OUT/results.sqlite``; generate every dataset still needed once,
into ``OUT/cache``; run the cells (loky, Dask, or in this process), committing each cell's rows
as it finishes; export ``OUT/results.csv``; write the report.
"""

from __future__ import annotations

import dataclasses
import json
import signal
import sys
import time
import uuid
from contextlib import ExitStack
from pathlib import Path

from gslbench.datasets.cache import DatasetCache
from gslbench.datasets.bounds import bounded
from gslbench.datasets.errors import InputError
from gslbench.datasets.safe_io import check_inside, safe_mkdir

from gslbench.benchmark.report.writer import check_section_names
from gslbench.benchmark.harness.backends import backend_name, dask_client, execute
from gslbench.benchmark.harness.cluster_data import (
    Transport, choose_transport, generate_to_files, run_cell_with_files, write_files,
)
from gslbench.benchmark.harness.config import BenchmarkConfig, Execution, load_config
from gslbench.benchmark.harness.logs import RunLogs
from gslbench.benchmark.harness.matrix import Cell, expand, skip_reason
from gslbench.benchmark.harness.progress import MethodEta, Progress, cell_seconds
from gslbench.benchmark.harness.provenance import git_commit, machine, package_versions
from gslbench.benchmark.harness.runner import (
    TRACEBACK_KEY, Condition, conditions, ensure_dataset, generate_datasets, needed_sources, run_cell, skipped_row,
)
from gslbench.benchmark.harness.lock import out_lock
from gslbench.benchmark.harness.preflight import check_datasets
from gslbench.benchmark.harness.signals import stop_on_signals, stopped_signal
from gslbench.benchmark.harness.store import CSV_NAME, DB_NAME, ResultStore, utc_now


def _say(message: str) -> None:
    print(f"gslbench run: {message}", file=sys.stderr, flush=True)


def effective_execution(config: BenchmarkConfig, jobs: int | None, scheduler: str | None) -> Execution:
    """``[execution]`` with the command-line overrides applied (``--scheduler`` implies Dask)."""
    execution = config.execution
    if jobs is not None:
        execution = dataclasses.replace(execution, jobs=bounded(jobs, "--jobs", "jobs"))
    if scheduler is not None:
        execution = dataclasses.replace(execution, backend="dask", scheduler=scheduler)
    return execution


def check_same_config(store: ResultStore, config: BenchmarkConfig, out: Path, force: bool) -> None:
    """Refuse an OUT whose last run was of another config (``force``: accept it, the old rows stay).

    Raises
    ------
    InputError
        OUT holds results of a different config and ``force`` is not set.
    """
    last = store.last_run()
    if last is None or last["config_key"] == config.key():
        return
    if not force:
        raise InputError(
            f"{out}: holds results of a different config (run {last['run_id']} of {last['started_at']}); "
            "use another --out, or --force to add this config's results (the old rows are kept)"
        )
    _say(f"--force: {out} holds results of another config; its rows stay beside this run's")


def generate_missing(config: BenchmarkConfig, cells: list[Cell], cache: Path, execution: Execution, quiet: bool,
                     transport: Transport | None) -> None:
    """Generate every dataset the cells need and the cache lacks, each once (a pooled source's
    parts are shared by its subsets): on local workers, or on the Dask cluster (``transport``),
    into ``OUT/cache`` either way."""
    safe_mkdir(cache, cache.parent)  # a link at OUT/cache is refused
    sources = DatasetCache(cache).missing(needed_sources(cells, config.robustness))
    if not sources:
        return
    progress = Progress(total=len(sources), desc="datasets", quiet=quiet, failures=False)
    try:
        if transport is None:
            done = generate_datasets(sources, cache, execution.jobs)
        elif transport.shared:
            done = execute(ensure_dataset, [(u, str(cache)) for u in sources], backend="dask", jobs=execution.jobs)
        else:
            done = (write_files(files, cache, cache.parent)
                    for files in execute(generate_to_files, [(u,) for u in sources], backend="dask", jobs=execution.jobs))
        for _ in done:
            progress.update("generated")
    finally:
        progress.close()


def _cell_tasks(plan: "Plan", cache: Path, transport: Transport | None) -> tuple[object, list[tuple]]:
    """The function and arguments of every planned cell: the cache folder, or (through the
    cluster) the cell's dataset files, each scattered into the cluster once."""
    if transport is None or transport.shared:
        return run_cell, [(c, plan.conditions[c.source.data_key()], str(cache)) for c in plan.to_run]
    from distributed import get_client

    client = get_client()
    scattered: dict[str, object] = {}
    tasks = []
    for c in plan.to_run:
        conds = plan.conditions[c.source.data_key()]
        for name in DatasetCache.files([cond.source for cond in conds]):
            if name not in scattered:
                scattered[name] = client.scatter((cache / name).read_bytes(), hash=False)
        tasks.append((c, conds, {name: scattered[name] for name in DatasetCache.files([cond.source for cond in conds])}))
    return run_cell_with_files, tasks


def _label(cell: Cell, rows: list[dict]) -> str:
    first = rows[0]
    acc = "" if first["accuracy"] is None else f" accuracy={first['accuracy']:.3f}"
    error = f" ({first['error']})" if first["status"] != "ok" else ""
    return f"{cell.variant} seed={cell.seed}: {first['status']}{acc}{error}"


@dataclasses.dataclass
class Plan:
    """What this invocation has to do."""

    conditions: dict[str, list[Condition]]  # data key -> conditions of its cells
    wanted: dict[str, list[str]]            # cell key -> condition names the config asks for
    to_run: list[Cell]
    n_done: int
    n_skipped: int


def record_run(store: ResultStore, cfg: BenchmarkConfig, cells: list[Cell], execution: Execution, backend: str) -> str:
    """Record a new run of ``cfg`` in the store's ``runs`` table (config, machine, versions, commit); return its id."""
    run_id = f"{time.strftime('%Y%m%dT%H%M%S', time.gmtime())}-{uuid.uuid4().hex[:6]}"
    store.start_run({
        "run_id": run_id, "config_key": cfg.key(), "config_toml": cfg.text, "config_json": cfg.canonical_json(),
        "started_at": utc_now(), "machine": machine(),
        "versions": json.dumps(package_versions(sorted({c.method for c in cells}))),
        "git_commit": git_commit(), "jobs": execution.jobs, "backend": backend,
    })
    return run_id


class FailFast(Exception):
    """``--fail-fast``: a cell failed; the run stops (its row and traceback are saved)."""

    def __init__(self, cell: Cell, row: dict):
        super().__init__(row["error"])
        self.cell, self.row = cell, row


def select_method(cells: list[Cell], cfg: BenchmarkConfig, method: str | None) -> list[Cell]:
    """The cells of one ``[[method]]`` name (``--method``), or all of them.

    Raises
    ------
    InputError
        If no ``[[method]]`` of the config has that name.
    """
    if method is None:
        return cells
    chosen = [c for c in cells if c.method == method]
    if not chosen:
        names = ", ".join(dict.fromkeys(m.name for m in cfg.methods))
        raise InputError(f"--method {method}: {cfg.path} has no [[method]] of that name; choose one of: {names}")
    return chosen


def plan_cells(store: ResultStore, cfg: BenchmarkConfig, cells: list[Cell], run_id: str, logs: RunLogs) -> Plan:
    """Skip the complete cells; record the ones their method declares invalid; the rest run."""
    conds: dict[str, list[Condition]] = {}
    for cell in cells:
        conds.setdefault(cell.source.data_key(), conditions(cell.source, cfg.robustness))
    wanted = {c.key: [cond.name for cond in conds[c.source.data_key()]] for c in cells}
    done = store.completed(wanted)
    store.relabel({c.key: c.variant for c in cells if c.key in done})
    to_run, n_skipped = [], 0
    for cell in (c for c in cells if c.key not in done):
        reason = skip_reason(cell)
        if reason is None:
            to_run.append(cell)
        else:
            store.write_cell(cell.key, [skipped_row(cell, reason)], wanted[cell.key], run_id)
            logs.skipped(cell.variant, cell.seed, cell.key, reason)
            n_skipped += 1
    return Plan(conds, wanted, to_run, len(done), n_skipped)


def run_planned(store: ResultStore, plan: Plan, n_cells: int, cache: Path, execution: Execution,
                run_id: str, quiet: bool, logs: RunLogs, fail_fast: bool = False,
                transport: Transport | None = None) -> int:
    """Run the planned cells, committing each as it finishes; return the number that failed.

    Each finished cell is a line of ``run.log``; a failed one's traceback goes to ``errors.log``.
    With ``fail_fast`` the first failure raises :class:`FailFast` (after it is saved).
    """
    if not plan.to_run:
        return 0
    by_key = {c.key: c for c in plan.to_run}
    fn, tasks = _cell_tasks(plan, cache, transport)
    failures = 0
    jobs = min(execution.jobs, len(tasks))  # no idle workers
    eta = MethodEta([c.method for c in plan.to_run], workers=jobs)
    progress = Progress(total=n_cells, initial=n_cells - len(plan.to_run), quiet=quiet, eta=eta)
    try:
        for key, rows in execute(fn, tasks, backend=execution.backend, jobs=jobs):
            store.write_cell(key, rows, plan.wanted[key], run_id)
            failed = rows[0]["status"] == "failed"
            failures += failed
            cell = by_key[key]
            if failed:
                logs.failed(cell.variant, cell.seed, key, rows[0]["error"], rows[0].get(TRACEBACK_KEY))
            else:
                logs.line(f"done {_label(cell, rows)}")
            progress.update(_label(cell, rows), failed=failed, method=cell.method, seconds=cell_seconds(rows))
            if failed and fail_fast:
                raise FailFast(cell, rows[0])
    finally:
        progress.close()
    return failures


def run_command(
    config: Path, out: Path, *, jobs: int | None = None, scheduler: str | None = None,
    force: bool = False, quiet: bool = False, report: bool = True, wait: float = 0.0,
    method: str | None = None, fail_fast: bool = False,
) -> int:
    """Run (or resume) the benchmark of ``config`` into ``out``.

    Parameters
    ----------
    config : Path
        Benchmark config TOML.
    out : Path
        Output directory: ``results.sqlite``, ``results.csv``, ``cache/``, the report.
    jobs : int, optional
        Local workers (overrides ``[execution].jobs``).
    scheduler : str, optional
        Dask scheduler address (overrides ``[execution]``; implies ``backend = "dask"``).
    force : bool
        Accept a config that differs from the one OUT was run with; old rows are kept.
    quiet : bool
        One log line per finished cell instead of a progress bar.
    report : bool
        Write the report (``gslbench.benchmark.report.writer.write_report``) at the end.
    wait : float
        Seconds to wait for another run holding OUT's lock (0: refuse at once).
    method : str, optional
        Run only the cells of this ``[[method]]`` name.
    fail_fast : bool
        Stop at the first failed cell and print its full traceback (no report).

    Returns
    -------
    int
        0; 1 if a cell failed (its row says why, ``OUT/errors.log`` its traceback; a rerun retries it); 128 + the signal number
        if Ctrl-C or SIGTERM stopped it (finished cells and the CSV are saved).

    Raises
    ------
    InputError
        Bad config or room file, work too large for this machine, a changed config without
        ``force``, an unreachable scheduler, OUT in use by another run, a foreign database.
    """
    started = time.perf_counter()
    wait = bounded(wait, "--wait", "wait")  # nan or inf would wait forever on a locked OUT
    cfg = load_config(config)
    check_section_names(cfg.report.sections, f"{cfg.path}: [report]")  # before anything runs
    execution = effective_execution(cfg, jobs, scheduler)
    cells = select_method(expand(cfg), cfg, method)
    # before anything is written, for every source: bad room files or maps, work that cannot fit
    check_datasets(needed_sources(cells, cfg.robustness), execution.jobs, str(cfg.path))
    out = Path(out).resolve()
    backend = backend_name(execution.backend, execution.jobs)
    try:
        with stop_on_signals():
            return _run(cfg, cells, execution, backend, out, force, quiet, report, wait, started, method, fail_fast)
    except (KeyboardInterrupt, SystemError) as exc:  # Ctrl-C or SIGTERM: the CSV is exported, the workers are gone
        signum = stopped_signal(exc)
        if signum is None:
            raise
        _say(f"stopped by {signal.Signals(signum).name}: every finished cell is saved in {out / DB_NAME} "
             f"and {out / CSV_NAME}; rerun the same command to resume")
        return 128 + signum


def _run(cfg: BenchmarkConfig, cells: list[Cell], execution: Execution, backend: str, out: Path, force: bool,
         quiet: bool, report: bool, wait: float, started: float, method: str | None = None,
         fail_fast: bool = False) -> int:
    with ExitStack() as stack:
        client = None
        if backend == "dask":  # before anything is written: an unreachable scheduler is bad input
            client = stack.enter_context(dask_client(execution.scheduler))
        out.mkdir(parents=True, exist_ok=True)
        stack.enter_context(out_lock(out, wait))  # one run per OUT
        safe_mkdir(out / "cache", out)  # links at OUT/cache or OUT/figures are refused now, not after the run
        if report:
            check_inside(out / "figures" / "report.png", out)
        store = stack.enter_context(ResultStore(out))
        check_same_config(store, cfg, out, force)
        run_id = record_run(store, cfg, cells, execution, backend)
        logs = RunLogs(out, run_id)
        only = f" (--method {method})" if method else ""
        commit = git_commit()
        logs.line(f"start: {cfg.path} into {out}{only}, git commit {commit or 'n/a'}")
        if commit is not None and commit.endswith("-dirty"):
            _say(f"note: the gslbench checkout has uncommitted changes (commit {commit}); the report will say so. "
                 "Commit first to make a report that names the code it was made from")
        plan = plan_cells(store, cfg, cells, run_id, logs)
        where = f"dask at {execution.scheduler}" if backend == "dask" else f"{backend}, jobs={execution.jobs}"
        counts = (f"{len(cells)} cells{only}: {plan.n_done} already done, {plan.n_skipped} skipped, "
                  f"{len(plan.to_run)} to run ({where})")
        logs.line(counts)
        _say(counts + (f"; skip reasons in {logs.run_log}" if plan.n_skipped else ""))
        transport = None if client is None else choose_transport(client, out / "cache", execution.datasets)
        logs.line(transport.description if transport else f"datasets: {out / 'cache'}, on this machine")
        try:
            generate_missing(cfg, plan.to_run, out / "cache", execution, quiet, transport)
            failures = run_planned(store, plan, len(cells), out / "cache", execution, run_id, quiet, logs, fail_fast,
                                  transport)
        except FailFast as stop:
            _fail_fast_stop(stop, logs)
            return 1
        finally:
            n_rows = store.export_csv(out / CSV_NAME)
        store.finish_run(run_id, time.perf_counter() - started)
        logs.line(f"finished: {n_rows} rows in {CSV_NAME}; {failures} failed cells in this run")
    tracebacks = f" (tracebacks in {logs.errors_log})" if failures else ""
    _say(f"{out / CSV_NAME}: {n_rows} rows; {failures} failed cells in this run"
         + (f"; rerun to retry them{tracebacks}" if failures else ""))
    _say(f"log: {logs.run_log}")
    if report:
        _write_report(out)
    return 1 if failures else 0


def _fail_fast_stop(stop: FailFast, logs: RunLogs) -> None:
    """Print the failed cell and its full traceback; the run stops without a report."""
    logs.line(f"stopped by --fail-fast at {stop.cell.variant} seed={stop.cell.seed}")
    _say(f"--fail-fast: {stop.cell.variant} seed={stop.cell.seed} failed: {stop.row['error']}")
    print(stop.row.get(TRACEBACK_KEY) or "(no traceback recorded)", file=sys.stderr, end="", flush=True)
    _say(f"traceback also in {logs.errors_log}; log: {logs.run_log}; fix it and rerun the same command to resume")


def _write_report(out: Path) -> None:
    try:
        from gslbench.benchmark.report.writer import write_report
    except ModuleNotFoundError as exc:
        if exc.name != "gslbench.benchmark.report.writer":
            raise
        _say("report skipped: gslbench.benchmark.report.writer is not available")
        return
    _say(f"report: {write_report(out)}")
