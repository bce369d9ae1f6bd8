"""The Dask backend: cells sent to an existing cluster (a 2-worker LocalCluster) give the same
results as the local backend; only timings may differ."""

from __future__ import annotations

import sqlite3
import textwrap

import distributed  # a hard dependency (dask[distributed] in pyproject.toml): no importorskip
import pytest

from gslbench.benchmark.cli.main import main

TIMINGS = {"prepare_train_ms_per_set", "prepare_ms_per_set", "train_s", "predict_s"}

CONFIG = """
[dataset]
train_per_room = 3
test_per_room = 2
seeds = [0, 1]

[[method]]
name = "nearest-centroid"
params = {metric = ["euclidean", "manhattan"], shrink = [0.0, 0.3]}

[[method]]
name = "rfnn"
params = {features = 1, max_epochs = 5}

[robustness]
rotation_deg = [36]
"""


def results(out):
    con = sqlite3.connect(out / "results.sqlite")
    cur = con.execute("SELECT * FROM results ORDER BY cell_key, condition")
    names = [d[0] for d in cur.description]
    return [{n: v for n, v in zip(names, row) if n not in TIMINGS} for row in cur]


@pytest.mark.slow
def test_dask_cluster_gives_the_same_results_as_the_local_backend(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text(textwrap.dedent(CONFIG))
    local = tmp_path / "local"
    assert main(["run", str(config), "--out", str(local), "--quiet", "--no-report"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = tmp_path / "dask"
        assert main(["run", str(config), "--out", str(remote), "--scheduler", cluster.scheduler_address,
                     "--quiet", "--no-report"]) == 0
    a, b = results(local), results(remote)
    assert len(a) == 2 * 5 * 3 and all(r["status"] == "ok" for r in a)
    assert a == b
    backends = sqlite3.connect(remote / "results.sqlite").execute("SELECT backend FROM runs").fetchall()
    assert backends == [("dask",)]


def test_an_unreachable_scheduler_is_bad_input(tmp_path, capsys):
    import dask

    config = tmp_path / "c.toml"
    config.write_text(textwrap.dedent(CONFIG))
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        status = main(["run", str(config), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9", "--quiet"])
    assert status == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
