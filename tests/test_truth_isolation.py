"""A method never sees the truth: only ``Run`` objects (mapped points, dead-reckoned poses) reach it.

Checked at the runner, the one place where generated datasets meet methods, on a real
generated dataset, so that it holds for every method, built-in or plugin.
"""

from __future__ import annotations

import dataclasses

import numpy as np

import gslbench.benchmark.harness.runner as runner
from gslbench.benchmark.harness.matrix import Cell, cell_key
from gslbench.benchmark.harness.runner import conditions, run_cell
from gslbench.datasets.dataset import Run, Tour
from gslbench.datasets.cache import DatasetCache, forget
from gslbench.datasets.simulator.source import RoomsSource
from gslbench.datasets.simulator.spec import DatasetSpec
from gslbench.methods.base import CloudMethod

SPEC = DatasetSpec(train_per_room=2, test_per_room=1, seed=3)


class Inspector(CloudMethod):
    """Records every object handed to ``prepare``; predicts from the cloud size only."""

    seen: list = []

    def prepare(self, runs):
        Inspector.seen.extend(runs)
        return super().prepare(runs)

    def fit(self, X, y):
        self.sizes_ = {len(c): label for c, label in zip(X, y)}
        return self

    def predict(self, X):
        return np.array([min(self.sizes_.items(), key=lambda kv: abs(kv[0] - len(c)))[1] for c in X])


def test_the_runner_hands_methods_runs_only(tmp_path, monkeypatch):
    DatasetCache(tmp_path).ensure(RoomsSource(spec=SPEC))
    monkeypatch.setattr(runner, "load_method", lambda name: Inspector)
    Inspector.seen = []
    source = RoomsSource(spec=SPEC)
    cell = Cell(source=source, method="inspector", params={}, variant="inspector", key=cell_key(source, "inspector", {}))
    _, rows = run_cell(cell, conditions(source, None), str(tmp_path))
    assert rows[0]["status"] == "ok", rows[0]["error"]
    assert len(Inspector.seen) == SPEC.train_per_room * 10 + SPEC.test_per_room * 10
    assert all(type(r) is Run for r in Inspector.seen)
    # a run is what the robot knows: its mapped points, dead-reckoned poses and, with tours (issue 23), the
    # runs of the rooms before it, the dead-reckoned drives and (training only) the rooms it was told
    assert [f.name for f in dataclasses.fields(Run)] == ["points", "poses_dr", "point_pose", "tour"]
    assert [f.name for f in dataclasses.fields(Tour)] == ["runs", "drives", "labels"]
    assert all(r.tour is None for r in Inspector.seen)  # the rooms source has no tours


def test_the_workers_dataset_holds_no_true_poses_or_points(tmp_path):
    cache = DatasetCache(tmp_path)
    full = cache.ensure(RoomsSource(spec=SPEC))
    assert full.poses_true.size > 0  # the cache file has them (for `gslbench show` and checks)
    forget()
    seen = cache.load(RoomsSource(spec=SPEC))
    assert seen.points_true is None and seen.poses_true.size == 0
    np.testing.assert_array_equal(seen.points, full.points)
