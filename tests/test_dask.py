"""The Dask backend: cells sent to an existing cluster (a 2-worker LocalCluster) give the same
results as the local backend; only timings and the machine facts (peak memory, worker) may differ.
Datasets reach the workers through a shared path or through the cluster (issue 15)."""

from __future__ import annotations

import sqlite3
import textwrap
from pathlib import Path

import distributed  # a hard dependency (dask[distributed] in pyproject.toml): no importorskip
import pytest
from building_maps import POOL_PARTS, two_offices, write_building

from gslbench.benchmark.cli.main import main
from gslbench.datasets.dataset import Dataset

TIMINGS = {"prepare_train_ms_per_set", "prepare_ms_per_set", "train_s", "predict_s", "peak_rss_mb", "worker"}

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
    """Every row without timings, machine facts and model sizes (see :func:`model_sizes`)."""
    con = sqlite3.connect(out / "results.sqlite")
    cur = con.execute("SELECT * FROM results ORDER BY cell_key, condition")
    names = [d[0] for d in cur.description]
    return [{n: v for n, v in zip(names, row) if n not in TIMINGS | {"model_bytes"}} for row in cur]


def model_sizes(out):
    """Cell key -> model bytes (a torch model's pickle differs by a few bytes from one process to
    another: 86,709 vs 86,744 bytes seen, so sizes are compared to 0.1 %)."""
    con = sqlite3.connect(out / "results.sqlite")
    return dict(con.execute("SELECT cell_key, model_bytes FROM results WHERE status = 'ok'"))


def same_sizes(a, b):
    return a.keys() == b.keys() and all(a[k] > 0 and abs(a[k] - b[k]) <= 1e-3 * a[k] for k in a)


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
    assert a == b and same_sizes(model_sizes(local), model_sizes(remote))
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


POOL = """
[dataset]
source = "pooled"
n_rooms = [3, "all"]
train_per_room = 3
test_per_room = 2
seeds = [0]

""" + POOL_PARTS + """

[[method]]
name = "nearest-centroid"

[[method]]
name = "scancontext"

[execution]
datasets = "MODE"

[report]
scale = true
"""


def _pool(tmp_path: Path, mode: str) -> Path:
    rooms, occ = two_offices()
    write_building(tmp_path / "maps" / "offices", rooms, occ)
    path = tmp_path / f"pool_{mode}.toml"
    path.write_text(textwrap.dedent(POOL).replace("MODE", mode))
    return path


def _log(out: Path) -> str:
    return (out / "run.log").read_text()


@pytest.mark.slow
def test_a_pooled_run_on_a_cluster_gives_the_local_results_whichever_way_datasets_travel(tmp_path):
    local = tmp_path / "local"
    assert main(["run", str(_pool(tmp_path, "auto")), "--out", str(local), "--quiet", "--no-report"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        outs = {}
        for mode in ("cluster", "auto"):
            outs[mode] = tmp_path / mode
            assert main(["run", str(_pool(tmp_path, mode)), "--out", str(outs[mode]), "--scheduler",
                         cluster.scheduler_address, "--quiet"]) == 0
    expected = results(local)
    assert len(expected) == 2 * 2 and all(r["status"] == "ok" for r in expected)
    assert {len(__import__("json").loads(r["rooms"])) for r in expected} == {3, 12}
    for out in outs.values():
        assert results(out) == expected and same_sizes(model_sizes(out), model_sizes(local))
    assert "datasets: through the cluster ([execution] datasets = \"cluster\")" in _log(outs["cluster"])
    assert "datasets: shared path" in _log(outs["auto"]) and "read by all 2 workers" in _log(outs["auto"])
    assert "datasets: " in _log(local) and "on this machine" in _log(local)
    # the datasets generated on the workers and sent back are the local ones, each generated once
    names = sorted(p.name for p in (local / "cache").glob("*.npz"))
    assert len(names) == 2 and sorted(p.name for p in (outs["cluster"] / "cache").glob("*.npz")) == names
    for name in names:
        a, b = Dataset.load_npz(local / "cache" / name), Dataset.load_npz(outs["cluster"] / "cache" / name)
        assert (a.points == b.points).all() and (a.images == b.images).all()
    peaks = sqlite3.connect(outs["cluster"] / "results.sqlite").execute("SELECT peak_rss_mb, worker FROM results").fetchall()
    assert all(peak > 50 and ":" in worker for peak, worker in peaks)
    report = (outs["cluster"] / "report.md").read_text()
    assert "## Scale" in report and "| N = 3 " in report and "Peak memory per worker process at N = 12" in report


def test_a_shared_datasets_mode_is_refused_when_a_worker_cannot_read_the_cache(tmp_path):
    from gslbench.benchmark.harness.cluster_data import choose_transport
    from gslbench.datasets.errors import InputError

    class Blind:  # a client whose workers read nothing the parent writes
        class scheduler:
            address = "tcp://example:8786"

        def run(self, fn, *args):
            return {"tcp://w1:1": True, "tcp://w2:2": False}

    cache = tmp_path / "cache"
    cache.mkdir()
    assert not choose_transport(Blind(), cache, "auto").shared
    assert "1 of 2 workers cannot read" in choose_transport(Blind(), cache, "auto").description
    with pytest.raises(InputError, match='datasets = "shared": 1 worker\\(s\\) cannot read'):
        choose_transport(Blind(), cache, "shared")
    assert list(cache.iterdir()) == []  # the probe is removed
