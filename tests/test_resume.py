"""Resuming: a run killed with SIGKILL mid-way, then rerun, gives exactly the rows of an
uninterrupted run (none lost, none duplicated); a changed config is refused without --force."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time

import pytest

from gslbench.benchmark.cli.main import main

#: timings and the machine facts of a cell (its process: peak memory, host:pid) differ from run to run
#: (and a torch model's pickle differs by a few bytes between processes: model_bytes)
TIMINGS = ("prepare_train_ms_per_set", "prepare_ms_per_set", "train_s", "predict_s", "peak_rss_mb", "worker",
           "model_bytes")

CONFIG = """
[dataset]
train_per_room = 2
test_per_room = 2
seeds = [0, 1]

[[method]]
name = "nearest-centroid"
params = {metric = ["euclidean", "manhattan"], shrink = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]}

[robustness]
sonar = [0.3]
"""
N_CELLS = 2 * 2 * 6


def results(out):
    con = sqlite3.connect(out / "results.sqlite")
    cur = con.execute("SELECT * FROM results ORDER BY cell_key, condition")
    names = [d[0] for d in cur.description]
    return [tuple(v for n, v in zip(names, row) if n not in TIMINGS) for row in cur]


def wait_for_a_finished_cell(db, proc, deadline_s=120.0):
    start = time.monotonic()
    while time.monotonic() - start < deadline_s:
        assert proc.poll() is None, "the run ended before it could be killed"
        if db.exists():
            con = sqlite3.connect(db, timeout=30)
            try:
                if con.execute("SELECT count(*) FROM sqlite_master WHERE name = 'cells'").fetchone()[0] and \
                        con.execute("SELECT count(*) FROM cells").fetchone()[0]:
                    return
            finally:
                con.close()
        time.sleep(0.02)
    raise AssertionError("no cell finished in time")


@pytest.fixture
def config(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(textwrap.dedent(CONFIG))
    return path


@pytest.mark.slow
def test_killed_run_resumes_to_exactly_the_uninterrupted_rows(tmp_path, config, capsys):
    reference = tmp_path / "reference"
    assert main(["run", str(config), "--out", str(reference), "--quiet", "--no-report"]) == 0

    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gslbench.benchmark.cli.main", "run", str(config), "--out", str(out), "--quiet", "--no-report"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )
    db = out / "results.sqlite"
    try:
        wait_for_a_finished_cell(db, proc)
        # hold the write lock: the run blocks at its next commit, so it is caught mid-way for sure
        lock = sqlite3.connect(db, timeout=30, isolation_level=None)
        lock.execute("BEGIN EXCLUSIVE")
        n_done = lock.execute("SELECT count(DISTINCT cell_key) FROM results").fetchone()[0]
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        lock.execute("ROLLBACK")
        lock.close()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    assert 0 < n_done < N_CELLS
    assert len(results(out)) == 3 * n_done  # test, sonar=0.3, none=0 per finished cell: nothing partial

    assert main(["run", str(config), "--out", str(out), "--quiet", "--no-report"]) == 0
    assert f"{N_CELLS} cells: {n_done} already done, 0 skipped, {N_CELLS - n_done} to run" in capsys.readouterr().err
    assert results(out) == results(reference)
    runs = sqlite3.connect(db).execute("SELECT finished_at IS NULL FROM runs ORDER BY started_at, rowid").fetchall()
    assert runs == [(1,), (0,)]  # the killed run never finished

    # a third run has nothing left to do
    assert main(["run", str(config), "--out", str(out), "--quiet", "--no-report"]) == 0
    assert f"{N_CELLS} cells: {N_CELLS} already done, 0 skipped, 0 to run" in capsys.readouterr().err
    assert results(out) == results(reference)


@pytest.mark.slow
def test_a_changed_config_is_refused_unless_forced(tmp_path, config, capsys):
    out = tmp_path / "out"
    assert main(["run", str(config), "--out", str(out), "--quiet", "--no-report"]) == 0
    before = results(out)
    capsys.readouterr()
    config.write_text(config.read_text().replace("sonar = [0.3]", "sonar = [0.2]"))
    assert main(["run", str(config), "--out", str(out), "--quiet", "--no-report"]) == 2
    err = capsys.readouterr().err
    assert "holds results of a different config" in err and "--force" in err and err.count("\n") == 1
    assert results(out) == before
    assert main(["run", str(config), "--out", str(out), "--quiet", "--no-report", "--force"]) == 0
    after = results(out)
    assert set(before) < set(after)  # the old rows stay
    conditions = sorted({r[1] for r in after})
    assert conditions == ["robustness:none=0", "robustness:sonar=0.2", "robustness:sonar=0.3", "test"]
    assert len(after) == 4 * N_CELLS
