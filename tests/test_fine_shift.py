"""Fine shifting (``gslbench.methods.kohonen.fine_shift``): the fast search against a brute-force oracle."""

from __future__ import annotations

import numpy as np
import pytest

from gslbench.methods.kohonen.fine_shift import (
    brute_force_fine_shift,
    candidate_rotations,
    candidate_shifts,
    fine_shift_search,
    nearest_node_score,
    rotate_about_centroid,
    shift_offsets,
)
from gslbench.methods.kohonen.fine_shift_table import DistanceTable
from gslbench.methods.kohonen.classifier import KohonenClassifier
from gslbench.methods.exact_sum import numpy_sum
from gslbench.methods.kohonen.nearest_node import CellIndex, all_node_distances, compiled_score, shifted_cell_sum


def oracle(cloud, nodes, shifts, rotations):
    """The brute force, written independently: one numpy (points x nodes) computation per candidate."""
    best_score, best_index = np.inf, -1
    for r, angle in enumerate(rotations):
        turned = rotate_about_centroid(cloud, float(angle))
        for s, shift in enumerate(shifts):
            q = turned + shift
            score = np.sqrt(((q[:, None, :] - nodes[None, :, :]) ** 2).sum(axis=-1)).min(axis=1).mean()
            if score < best_score:  # strict: the first of equal scores wins, like argmin
                best_score, best_index = score, r * len(shifts) + s
    return best_score, best_index


def search(cloud, nodes_per_room, shift_range, step, rotations=(), extent=None):
    n_steps = len(shift_offsets(shift_range, step)) // 2
    if extent is None:
        extent = tuple(np.concatenate(nodes_per_room).max(axis=0))
    table = DistanceTable.build(nodes_per_room, n_steps, step, extent)
    shifts, rots = candidate_shifts(shift_range, step), candidate_rotations(rotations)
    return fine_shift_search(cloud, nodes_per_room, table, shifts, rots), shifts, rots


def random_maps(rng, n_rooms=3, n_nodes=25):
    return [rng.uniform(0, [6.0, 5.0], size=(n_nodes, 2)) for _ in range(n_rooms)]


# ---------------------------------------------------------------------- candidates
def test_candidate_lattice_is_symmetric_and_x_major():
    o = shift_offsets(0.5, 0.05)
    assert len(o) == 21 and o[10] == 0.0 and np.isclose(o[0], -0.5) and np.isclose(o[-1], 0.5)
    shifts = candidate_shifts(0.1, 0.05)
    assert shifts.shape == (25, 2)
    assert np.allclose(shifts[:5, 0], -0.1) and np.allclose(shifts[:5, 1], o[8:13])
    assert candidate_rotations((2.0, 0.0, -2.0, 2.0)).tolist() == [0.0, 2.0, -2.0]


def test_compiled_score_is_bit_identical_to_numpy():
    rng = np.random.default_rng(1)
    for n in (1, 5, 7, 9, 130, 1000, 2501):  # below, inside and beyond numpy's pairwise-sum blocks
        pts, nodes = rng.normal(size=(n, 2)) * 3, rng.normal(size=(40, 2)) * 3
        assert compiled_score(pts, nodes) == nearest_node_score(pts, nodes)


def test_cell_index_finds_the_nearest_node_bit_for_bit():
    rng = np.random.default_rng(5)
    maps = random_maps(rng, n_rooms=2, n_nodes=30)
    index = CellIndex.build(maps, np.array([-1.0, -1.0]), (8.0, 7.0))
    assert 1 <= index.mean_candidates < 6  # short lists: the point of the index
    counts = np.diff(index.starts, axis=1)
    short = counts <= 2
    assert short.mean() > 0.5 and (index.pairs[~short] == -1).all()
    first, last = index.members[index.starts[:, :-1]], index.members[index.starts[:, 1:] - 1]
    assert np.array_equal(index.pairs[short], np.stack([first[short], last[short]], axis=-1))
    pts = rng.uniform(-2, 9, size=(5000, 2))  # some off the grid, which fall back to every node
    xs, ys = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
    for room, nodes in enumerate(maps):
        nx, ny = np.ascontiguousarray(nodes[:, 0]), np.ascontiguousarray(nodes[:, 1])
        via_cells, via_all = np.empty(len(pts)), np.empty(len(pts))
        fi = np.floor((xs + 1.0) / index.cell_m).astype(np.int64)  # each point's index cell, no shift
        fj = np.floor((ys + 1.0) / index.cell_m).astype(np.int64)
        shifted_cell_sum(xs, ys, fi, fj, 0, 0, 0.0, 0.0, 0, nx, ny, *index.shape, index.pairs[room], index.starts[room],
                         index.members, np.arange(len(pts)), via_cells)
        all_node_distances(xs, ys, nx, ny, via_all)
        numpy = np.sqrt(((pts[:, None, :] - nodes[None]) ** 2).sum(-1).min(axis=1))
        assert np.array_equal(via_cells, numpy) and np.array_equal(via_all, numpy)


def test_shifted_cell_sum_is_numpys_sum_of_distances_even_on_cell_edges():
    """Integer cell offsets instead of a division per point: still every point's nearest node."""
    rng = np.random.default_rng(6)
    maps = random_maps(rng, n_rooms=2, n_nodes=30)
    table = DistanceTable.build(maps, 4, 0.05, (6.0, 5.0))
    cells, step, x0 = table.cells, table.step, table.origin
    assert cells.cell_m == 2 * step and table.cell_bits == 1  # 10 cm cells, two 5 cm steps wide
    # points on lattice lines (where rounding decides the cell), inside, and beyond the index
    on_edges = x0 + step * rng.integers(0, 130, size=(400, 2)) + rng.choice([0.0, 1e-15, -1e-15], size=(400, 2))
    pts = np.concatenate([on_edges, rng.uniform(-1.5, 8.5, size=(400, 2))])
    xs, ys = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
    fi = np.floor((xs - x0[0]) / step).astype(np.int64)
    fj = np.floor((ys - x0[1]) / step).astype(np.int64)
    shifts = candidate_shifts(0.2, step)
    for room, nodes in enumerate(maps):
        nx, ny = np.ascontiguousarray(nodes[:, 0]), np.ascontiguousarray(nodes[:, 1])
        for k in rng.choice(len(shifts), size=8, replace=False):
            a, b = np.rint(shifts[k] / step).astype(np.int64)
            q = pts + shifts[k]
            numpy = np.sqrt(((q[:, None, :] - nodes[None]) ** 2).sum(-1).min(axis=1))
            slots = rng.permutation(len(pts))
            dist = np.full(len(pts), np.nan)
            total = shifted_cell_sum(xs, ys, fi, fj, a, b, shifts[k][0], shifts[k][1], table.cell_bits, nx, ny,
                                     *cells.shape, cells.pairs[room], cells.starts[room], cells.members, slots, dist)
            expected = 0.0
            for d in numpy:  # the same sequential sum
                expected += d
            assert total == expected
            assert np.array_equal(dist[slots], numpy)  # each distance written to its slot


def test_block_sums_bound_each_block_and_add_up():
    """The premise of dropping a candidate part-way: every block's exact sum is within its slack."""
    rng = np.random.default_rng(7)
    maps = random_maps(rng)
    table = DistanceTable.build(maps, 6, 0.05, (6.0, 5.0))
    shifts = candidate_shifts(0.3, 0.05)
    cloud = np.concatenate([rng.uniform(0, [6, 5], size=(250, 2)), rng.uniform(-1, 8, size=(50, 2))])
    blocks = table.block_sums(cloud, 8)
    assert np.array_equal(np.sort(blocks.order), np.arange(len(cloud))) and blocks.block_starts[-1] == len(cloud)
    approx, bound = table.approximate_scores(cloud)
    assert np.allclose(blocks.sums.sum(axis=0) * table.quantum / len(cloud), approx, rtol=0, atol=1e-12)
    assert np.isclose(blocks.slack.sum() / len(cloud), bound)
    for k in range(8):
        part = cloud[blocks.order[blocks.block_starts[k]:blocks.block_starts[k + 1]]]
        exact = np.array([[len(part) * nearest_node_score(part + t, m) for t in shifts] for m in maps])
        assert np.abs(blocks.sums[k] * table.quantum - exact).max() <= blocks.slack[k]


def test_table_bound_holds_for_every_candidate():
    rng = np.random.default_rng(2)
    maps = random_maps(rng)
    table = DistanceTable.build(maps, 6, 0.05, (6.0, 5.0))
    shifts = candidate_shifts(0.3, 0.05)
    inside, beyond = rng.uniform(0, [6, 5], size=(300, 2)), rng.uniform(-1, 8, size=(100, 2))
    for cloud in (inside, beyond):  # points beyond the table snap to its edge: a looser bound, still a bound
        approx, bound = table.approximate_scores(cloud)
        exact = np.array([[nearest_node_score(cloud + t, m) for t in shifts] for m in maps])
        assert np.abs(approx - exact).max() <= bound
    assert table.approximate_scores(inside)[1] < 0.01  # a useful bound (2 cm cells), not a vacuous one


# ---------------------------------------------------------------------- against the oracle
@pytest.mark.slow
@pytest.mark.parametrize("rotations", [(), (-3.0, 3.0)])
def test_random_clouds_match_the_oracle(rotations):
    rng = np.random.default_rng(3)
    maps = random_maps(rng)
    n_dropped = 0
    for trial in range(4):
        base = maps[trial % len(maps)]
        cloud = base[rng.integers(len(base), size=150)] + rng.normal(0, 0.15, size=(150, 2)) + rng.uniform(-0.3, 0.3, 2)
        found, shifts, rots = search(cloud, maps, 0.3, 0.05, rotations)
        for room, nodes in enumerate(maps):
            score, index = oracle(cloud, nodes, shifts, rots)
            assert brute_force_fine_shift(cloud, nodes, shifts, rots) == (score, index)
            assert found.index[room] == index
            assert found.scores[room] == score  # bit for bit
        assert found.n_scored < len(maps) * len(shifts) * len(rots) / 2  # the table did prune
        n_dropped += found.n_dropped
    assert n_dropped > 0  # and some candidates were dropped part-way, the results unchanged


@pytest.mark.slow
def test_ties_go_to_the_lowest_candidate_index():
    # one node at the origin, one point at x = 0.25: shifts -0.5 and 0 both leave it 0.25 away
    nodes, cloud = [np.zeros((1, 2))], np.array([[0.25, 0.0]])
    found, shifts, rots = search(cloud, nodes, 1.0, 0.5, extent=(1.0, 1.0))
    score, index = oracle(cloud, nodes[0], shifts, rots)
    assert score == 0.25 and shifts[index].tolist() == [-0.5, 0.0]
    assert (found.index[0], found.scores[0]) == (index, score)


def test_a_displaced_cloud_is_shifted_back():
    rng = np.random.default_rng(4)
    walls = np.concatenate([np.column_stack([np.linspace(0, 5, 60), np.zeros(60)]),
                            np.column_stack([np.zeros(40), np.linspace(0, 4, 40)]),
                            np.column_stack([np.linspace(1, 2, 15), np.full(15, 2.5)])])
    cloud = walls[rng.integers(len(walls), size=400)] + rng.normal(0, 0.01, (400, 2)) + np.array([0.2, -0.15])
    found, shifts, _ = search(cloud, [walls], 0.5, 0.05)
    assert np.allclose(shifts[found.index[0]], [-0.2, 0.15])


@pytest.mark.slow
def test_real_clouds_match_the_oracle(small_dataset):
    """The Kohonen method's fine shifting on simulated sets equals the brute force, room by room."""
    km = KohonenClassifier(map_shape=(6, 6), iterations=500, shift_range_m=0.3, random_state=0)
    km.fit(km.prepare(small_dataset.runs("train")), small_dataset.labels[small_dataset.indices("train")])
    test = small_dataset.indices("test")
    moved = km.prepare_fitted(km.prepare([small_dataset.run(int(i)) for i in test[::20]]))  # 2 sets, rooms 0 and 5
    scores = km.scores(moved)
    for i, cloud in enumerate(moved.clouds):
        for room, nodes in enumerate(km.nodes_):
            score, index = oracle(cloud, nodes, km.shifts_, km.rotations_)
            assert scores[i, room] == score
            assert np.array_equal(moved.shifts[i, room], km.shifts_[index])


def test_numpy_sum_over_the_count_is_numpys_mean():
    """The fine shift's exact score: numpy's mean of the distances, reproduced in the compiled kernel."""
    rng = np.random.default_rng(12)
    for n in (1, 7, 8, 127, 128, 129, 1000, 2531, 5000):
        d = rng.gamma(0.5, 0.05, n)
        assert numpy_sum(d) / n == d.mean(), n
