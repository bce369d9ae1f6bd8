"""Fault injection, issue 11 finding 9: Ctrl-C and SIGTERM sent to a real ``gslbench run``.

Each case asserts: the run stops within seconds with its exit status (128 + the signal), its
stderr has no traceback and ends in one line saying what was saved, the CSV holds every row
of the store, no worker process is left, and a rerun finishes the work."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

pytestmark = pytest.mark.slow

SLOW_CELLS = """
[dataset]
train_per_room = 3
test_per_room = 3
seeds = [0, 1]

[[method]]
name = "rfnn"
params = {features = [1, 2, 3], max_epochs = 300}
"""
N_CELLS = 6
BIG_DATASETS = """
[dataset]
train_per_room = 60
test_per_room = 60
seeds = [0, 1, 2, 3]

[[method]]
name = "nearest-centroid"
"""


def start(config: Path, out: Path, jobs: int, log: Path) -> subprocess.Popen:
    """``gslbench run`` in its own process group (as a terminal runs it), stderr to ``log``."""
    return subprocess.Popen(
        [sys.executable, "-P", "-m", "gslbench.benchmark.cli.main", "run", str(config), "--out", str(out),
         "--jobs", str(jobs), "--quiet", "--no-report"],
        stdout=subprocess.DEVNULL, stderr=log.open("w"), start_new_session=True,
    )


def wait_until(predicate, proc: subprocess.Popen, deadline_s: float = 240.0) -> None:
    started = time.monotonic()
    while time.monotonic() - started < deadline_s:
        assert proc.poll() is None, "the run ended before it could be stopped"
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError("the run never reached the point to stop it at")


def finished_cells(db: Path) -> int:
    if not db.exists():
        return 0
    con = sqlite3.connect(db, timeout=30)
    try:
        has = con.execute("SELECT count(*) FROM sqlite_master WHERE name = 'cells'").fetchone()[0]
        return con.execute("SELECT count(*) FROM cells").fetchone()[0] if has else 0
    finally:
        con.close()


def stop(proc: subprocess.Popen, signum: int, group: bool) -> tuple[int, float, list[psutil.Process]]:
    """Send the signal (to the whole group, as Ctrl-C does, or to the parent alone, as ``kill`` does);
    return the exit status, the seconds it took, and the workers that were alive before."""
    workers = psutil.Process(proc.pid).children(recursive=True)
    sent = time.monotonic()
    if group:
        os.killpg(proc.pid, signum)
    else:
        proc.send_signal(signum)
    status = proc.wait(timeout=60)
    return status, time.monotonic() - sent, workers


def assert_clean_stop(status: int, seconds: float, workers: list[psutil.Process], log: Path, out: Path, signum: int):
    err = log.read_text()
    assert status == 128 + signum, err
    assert seconds < 15, seconds
    assert "Traceback" not in err and "Error" not in err, err
    assert err.splitlines()[-1].startswith(f"gslbench run: stopped by {signal.Signals(signum).name}"), err
    gone, alive = psutil.wait_procs(workers, timeout=10)
    assert alive == [], alive
    if (out / "results.sqlite").exists():
        con = sqlite3.connect(out / "results.sqlite")
        n_rows = con.execute("SELECT count(*) FROM results").fetchone()[0]
        con.close()
        assert len((out / "results.csv").read_text().splitlines()) == 1 + n_rows


@pytest.mark.parametrize("signum, group", [(signal.SIGTERM, False), (signal.SIGINT, True)])
def test_9_a_signal_during_the_cells_stops_cleanly_and_a_rerun_finishes(tmp_path, signum, group):
    config = tmp_path / "c.toml"
    config.write_text(SLOW_CELLS)
    out, log = tmp_path / "out", tmp_path / "err.log"
    proc = start(config, out, jobs=2, log=log)
    wait_until(lambda: finished_cells(out / "results.sqlite") >= 1, proc)
    assert_clean_stop(*stop(proc, signum, group), log, out, signum)
    assert finished_cells(out / "results.sqlite") < N_CELLS
    rerun = subprocess.run([sys.executable, "-P", "-m", "gslbench.benchmark.cli.main", "run", str(config), "--out",
                            str(out), "--quiet", "--no-report"], capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert finished_cells(out / "results.sqlite") == N_CELLS


@pytest.mark.parametrize("jobs", [1, 2])
def test_9_ctrl_c_during_dataset_generation_stops_cleanly(tmp_path, jobs):
    config = tmp_path / "c.toml"
    config.write_text(BIG_DATASETS)
    out, log = tmp_path / "out", tmp_path / "err.log"
    proc = start(config, out, jobs=jobs, log=log)
    wait_until(lambda: "to run" in log.read_text(), proc)
    time.sleep(1.0)  # inside the simulator
    assert_clean_stop(*stop(proc, signal.SIGINT, group=True), log, out, signal.SIGINT)
