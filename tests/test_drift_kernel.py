"""Issue 27: driftmatch's and frontier's compiled recall kernel gives the old kernel's scores to the last bit."""

from __future__ import annotations

import numpy as np
import pytest

from gslbench.benchmark.perf.recall_baseline import baseline_class
from gslbench.methods.drift.classifier import DriftMatchClassifier
from gslbench.methods.drift.fields import Field, rigid_search
from gslbench.methods.drift.frontier import FrontierMatchClassifier
from gslbench.methods.drift.global_search import CoarsePyramids, _best_lags, cloud_cells
from gslbench.methods.drift.placement import rigid_search_rotated
from gslbench.methods.exact_sum import numpy_sum
from gslbench.methods.tiny_rooms import tiny_rooms


def test_numpy_sum_is_numpys_pairwise_sum():
    rng = np.random.default_rng(0)
    for n in list(range(0, 40)) + [127, 128, 129, 200, 257, 1000]:
        a = rng.uniform(0, 1, n) ** 3 * 1e3
        assert numpy_sum(a) == np.sum(a), n


@pytest.mark.parametrize("cls, params", [
    (DriftMatchClassifier, {"map_passes": 1}),
    (DriftMatchClassifier, {"map_passes": 1, "shortlist": 2}),
    (DriftMatchClassifier, {"map_passes": 1, "rotation_range_deg": 180.0, "rotation_step_deg": 30.0}),
    (FrontierMatchClassifier, {"map_passes": 1, "max_turn_error_deg": 6.0}),
])
def test_new_kernel_scores_equal_the_old_kernels(cls, params):
    """Fit (whose registration aligns runs too) and recall with each kernel: the same maps, scores, labels."""
    train_runs, y_train, test_runs, y_test = tiny_rooms(train_per_room=3, test_per_room=3)
    new, old = cls(**params), baseline_class(cls)(**params)
    new.fit(new.prepare(train_runs), y_train)
    old.fit(old.prepare(train_runs), y_train)
    for a, b in zip(new.maps_.fine, old.maps_.fine):
        assert np.array_equal(a.values, b.values) and (a.x0, a.y0) == (b.x0, b.y0)
    X = new.prepare(test_runs)
    scores_new, scores_old = new.decision_function(X), old.decision_function(X)
    assert np.array_equal(scores_new, scores_old)
    assert np.array_equal(new.predict(X), old.predict(X))
    assert np.isfinite(scores_new).sum() == len(X) * min(len(new.classes_), params.get("shortlist", 0) or len(new.classes_))


def test_branch_and_bound_finds_the_dense_correlations_maximum():
    """Every room's and angle's best lag by branch and bound equals the maximum of the dense correlation."""
    rng = np.random.default_rng(3)
    fields = [Field(rng.gamma(0.3, 2.0, (ny, nx)), 0.0, 0.0, 0.5, -1.0) for ny, nx in ((9, 14), (17, 6), (4, 4))]
    radius = 2.0
    pyramids = CoarsePyramids.from_fields(fields, radius)
    points = rng.normal(0, 1.0, (60, 2))
    angles = np.radians([-20.0, 0.0, 35.0])
    cells, weights, counts = cloud_cells(points, radius, 0.5, angles)
    cc = pyramids.cloud_cells
    best, lag_y, lag_x = _best_lags(pyramids.values, pyramids.offsets, pyramids.shapes, np.arange(3), cells, weights, counts,
                                    cc, 64, pyramids.levels)
    for r, f in enumerate(fields):
        ny, nx = f.values.shape
        padded = np.zeros((ny + 2 * cc, nx + 2 * cc))
        padded[cc:cc + ny, cc:cc + nx] = f.values.astype(np.float32)
        for a in range(len(angles)):
            cy, cx, w = cells[a, :counts[a], 0], cells[a, :counts[a], 1], weights[a, :counts[a]]
            dense = np.array([[np.sum(w * padded[cy + ly + cc, cx + lx + cc]) for lx in range(-cc, nx)] for ly in range(-cc, ny)])
            assert best[r, a] == pytest.approx(dense.max(), rel=1e-12)
            assert dense[lag_y[r, a] + cc, lag_x[r, a] + cc] == pytest.approx(dense.max(), rel=1e-12)


@pytest.mark.parametrize("integer_field", [False, True])
def test_rigid_search_rotated_equals_rigid_search(integer_field):
    """Cells found once per shift coordinate: the same transform and score as ``fields.rigid_search``, ties included.

    An integer-valued field makes many shifts tie (the first must win); the cloud reaches past
    the field's edges (points off the field add nothing).
    """
    rng = np.random.default_rng(7)
    values = rng.integers(0, 3, (23, 31)).astype(float) if integer_field else rng.gamma(0.5, 1.0, (23, 31))
    x0, y0, cell = -0.3, 0.2, 0.05
    for trial in range(20):
        px = rng.uniform(-0.4, 1.8, 150)
        py = rng.uniform(0.0, 1.5, 150)
        base = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)])
        angles = np.radians(np.arange(-2.5, 2.5 + 1e-9, 1.0)) if trial % 2 else np.zeros(1)
        step = (0.125, 0.05, 0.03)[trial % 3]
        grid = step * np.arange(-4, 5)
        shifts = np.array(np.meshgrid(grid, grid)).reshape(2, -1).T.copy()
        expected = rigid_search(px, py, base, angles, shifts, values, x0, y0, 1.0 / cell)
        got = rigid_search_rotated(px, py, base, angles, shifts, values, x0, y0, 1.0 / cell)
        assert np.array_equal(got[0], expected[0]) and got[1] == expected[1], trial


def _cloud_cells_reference(points, radius, cell, angles):
    """The distinct occupied cells and their counts per angle, by ``np.unique`` (raster order)."""
    cc = int(np.ceil(2 * radius / cell))
    centre = points.mean(axis=0)
    out = []
    for a in angles:
        c, s = np.cos(a), np.sin(a)
        dx, dy = points[:, 0] - centre[0], points[:, 1] - centre[1]
        ix = np.floor((c * dx - s * dy + radius) / cell).astype(np.int64)
        iy = np.floor((s * dx + c * dy + radius) / cell).astype(np.int64)
        inside = (ix >= 0) & (ix < cc) & (iy >= 0) & (iy < cc)
        keys, counts = np.unique(iy[inside] * cc + ix[inside], return_counts=True)
        out.append((np.column_stack(np.divmod(keys, cc)), counts.astype(float)))
    return out


def test_cloud_cells_are_the_distinct_occupied_cells():
    rng = np.random.default_rng(11)
    points = rng.normal(0, 2.0, (300, 2))
    angles = np.radians([-40.0, 0.0, 17.0, 90.0])
    cells, weights, counts = cloud_cells(points, 3.0, 0.5, angles)  # some points fall outside the square
    for a, (ref_cells, ref_counts) in enumerate(_cloud_cells_reference(points, 3.0, 0.5, angles)):
        assert counts[a] == len(ref_cells) < len(points)
        assert np.array_equal(cells[a, :counts[a]], ref_cells)
        assert np.array_equal(weights[a, :counts[a]], ref_counts)
        assert weights[a, counts[a]:].sum() == 0
