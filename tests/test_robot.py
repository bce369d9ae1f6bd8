"""Robot motion, exploration and dead reckoning, checked with plain geometry."""

from __future__ import annotations

import numpy as np
import pytest

from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.cspace import CELL_M, _free_grid, free_space, line_of_sight
from gslbench.datasets.simulator.generate import RoomModel, simulate_run
from gslbench.datasets.simulator.geometry import point_segment_distance, points_in_polygon
from gslbench.datasets.simulator.robot import SW_TOLERANCE_M
from gslbench.datasets.rooms import load_rooms
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec, ExplorationSpec

ROOMS = load_rooms()
MODELS = {r.name: RoomModel(r, 0.25) for r in ROOMS}
RADIUS = 0.25
HARD = Corruption(sonar=0.15, rotation_deg=18.0, translation=0.10)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _runs(name, corruption, n=3, spec=DatasetSpec(), seed=0):
    model = MODELS[name]
    index = [r.name for r in ROOMS].index(name)
    return [simulate_run(model, stream_keys(seed, 1, index, k), corruption, spec) for k in range(n)]


def _in_free_space(room, points, clearance=RADIUS):
    """Robot centre inside the walls, outside furniture and at least ``clearance`` from every edge."""
    inside = points_in_polygon(points, room.boundary)
    for o in room.obstacles:
        inside &= ~points_in_polygon(points, o)
    distance = point_segment_distance(points, room.segments()).min(axis=1)
    return inside & (distance >= clearance - 1e-9)


def _trajectory_samples(poses, step=0.02):
    """Points every ``step`` metres along the polyline through the firing positions."""
    out = [poses[:1, :2]]
    for a, b in zip(poses[:-1, :2], poses[1:, :2]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        out.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    return np.vstack(out)


@pytest.mark.parametrize("name", [r.name for r in ROOMS])
def test_trajectories_never_leave_free_space(name):
    room = MODELS[name].room
    for run in _runs(name, HARD):
        samples = _trajectory_samples(run.poses_true)
        assert np.all(_in_free_space(room, samples))


@pytest.mark.parametrize("name", [r.name for r in ROOMS])
def test_free_space_is_one_region_in_builtin_rooms(name):
    """The robot's region (largest component) is all the free space of every built-in room."""
    g = MODELS[name].geometry
    sp = MODELS[name].space
    ny, nx = sp.free.shape
    every = _free_grid(g.segs, sp.x0, sp.y0, sp.cell, nx, ny, RADIUS + sp.cell * np.sqrt(0.5))
    np.testing.assert_array_equal(every, sp.free)


def _believed_sw_gap(run, free_points):
    """For each firing: how far (metres along the believed south-west diagonal) the free space
    extends beyond the robot in the direction it believes is south-west."""
    delta = _wrap(run.poses_dr[:, 2] - run.poses_true[:, 2])
    # believed x + y of a true point p is u . p + const, u = R(delta)^T (1, 1)
    u = np.column_stack([np.cos(delta) + np.sin(delta), np.cos(delta) - np.sin(delta)]) / np.sqrt(2)
    robot = np.sum(u * run.poses_true[:, :2], axis=1)
    return robot - (u @ free_points.T).min(axis=1)


@pytest.mark.parametrize("name", [r.name for r in ROOMS])
@pytest.mark.parametrize("start_error", [0.0, 180.0])
def test_believed_south_west_extreme_is_visited(name, start_error):
    """In every set some firing stands at the free space's extreme in the believed SW direction.

    The free space is the planner's documented one: centres at least radius + half a cell
    diagonal from every edge (cspace.py), found here by plain geometry on a 5 cm grid.
    """
    room = MODELS[name].room
    lo, hi = room.boundary.min(axis=0), room.boundary.max(axis=0)
    xs, ys = np.meshgrid(np.arange(lo[0], hi[0], 0.05), np.arange(lo[1], hi[1], 0.05))
    grid = np.column_stack([xs.ravel(), ys.ravel()])
    margin = CELL_M * np.sqrt(0.5)
    free_points = grid[_in_free_space(room, grid, RADIUS + margin)]
    # the leg ends within SW_TOLERANCE_M of a cell centre, itself within margin of the extreme
    tolerance = SW_TOLERANCE_M + margin + 0.05
    spec = DatasetSpec(start_heading_error_deg=start_error)
    for run in _runs(name, HARD, n=3, spec=spec):
        assert _believed_sw_gap(run, free_points).min() <= tolerance


def test_zero_corruption_dead_reckoning_is_the_truth_shifted():
    for run in _runs("l-shaped", Corruption()):
        np.testing.assert_allclose(run.poses_dr[0, :2], 0.0)
        np.testing.assert_allclose(run.poses_dr[:, :2] - run.poses_dr[0, :2], run.poses_true[:, :2] - run.poses_true[0, :2], atol=1e-9)
        np.testing.assert_allclose(_wrap(run.poses_dr[:, 2] - run.poses_true[:, 2]), 0.0, atol=1e-9)


def _turns(poses):
    return np.flatnonzero(np.abs(_wrap(np.diff(poses[:, 2]))) > 1e-12) + 1


def test_rotation_corruption_per_turn_is_bounded_and_gaussian_like():
    c_r = 9.0
    errors = []
    for run in _runs("workshop", Corruption(rotation_deg=c_r), n=6):
        true_turn = _wrap(np.diff(run.poses_true[:, 2]))
        dr_turn = _wrap(np.diff(run.poses_dr[:, 2]))
        e = _wrap(true_turn - dr_turn)  # actual turn = commanded turn + e_r
        turns = np.abs(true_turn) > 1e-12
        assert np.all(np.abs(e[~turns]) < 1e-9)  # no heading change without a turn
        errors.append(e[turns])
        # translation untouched: commanded legs equal actual legs
        np.testing.assert_allclose(np.hypot(*np.diff(run.poses_dr[:, :2], axis=0).T), np.hypot(*np.diff(run.poses_true[:, :2], axis=0).T), atol=1e-9)
    e = np.degrees(np.concatenate(errors))
    assert len(e) > 60
    assert np.all(np.abs(e) <= c_r + 1e-9)
    assert 0.5 < np.mean(np.abs(e) <= c_r / 3) < 0.85  # 68 % for the 6-sigma Gaussian, 33 % uniform


def test_translation_corruption_scales_each_leg():
    c_t = 0.10
    ratios = []
    for run in _runs("conference", Corruption(translation=c_t), n=6):
        step_true = np.hypot(*np.diff(run.poses_true[:, :2], axis=0).T)
        step_dr = np.hypot(*np.diff(run.poses_dr[:, :2], axis=0).T)
        moving = step_true > 1e-9
        ratios.append(step_true[moving] / step_dr[moving])  # actual = commanded (1 + e_t)
    r = np.concatenate(ratios) - 1.0
    assert r.min() >= -c_t - 1e-9 and r.max() <= c_t + 1e-9
    assert np.std(r) > 0.01


def test_ring_fires_every_fire_every_m_of_odometer_and_at_stops():
    spec = DatasetSpec(exploration=ExplorationSpec(fire_every_m=0.4))
    for run in _runs("lab-a", HARD, spec=spec):
        step_dr = np.hypot(*np.diff(run.poses_dr[:, :2], axis=0).T)
        assert step_dr.max() <= 0.4 + 1e-9
        # every turn happens at a firing (a stop), so each step is one straight piece
        turns = _turns(run.poses_true)
        assert len(turns) >= spec.exploration.waypoints


def test_start_heading_error_is_uniform_in_range():
    spec = DatasetSpec(start_heading_error_deg=90.0)
    model = MODELS["office-a"]
    errs = [
        _wrap(r.poses_dr[0, 2] - r.poses_true[0, 2])
        for r in (simulate_run(model, stream_keys(0, 1, 0, k), Corruption(), spec) for k in range(40))
    ]
    errs = np.degrees(errs)
    assert np.all(np.abs(errs) <= 90 + 1e-9) and np.std(errs) > 30


def test_runs_vary_from_set_to_set():
    a, b = _runs("office-b", Corruption(), n=2)
    assert not np.allclose(a.poses_true[0], b.poses_true[0])


def test_line_of_sight_refuses_blocked_moves():
    sp = MODELS["conference"].space  # central table from (2, 2) to (6, 4)
    assert not line_of_sight(sp.free, sp.x0, sp.y0, sp.cell, 1.0, 3.0, 7.0, 3.0)
    assert line_of_sight(sp.free, sp.x0, sp.y0, sp.cell, 1.0, 1.0, 7.0, 1.0)


def test_free_space_cells_keep_the_disc_clear():
    room = MODELS["storage"].room
    sp = free_space(room.segments(), RADIUS)
    corners = sp.centres()[:, None, :] + np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]]) * sp.cell / 2
    assert np.all(_in_free_space(room, corners.reshape(-1, 2)))
