"""The sonar model against plain geometry and a brute-force reference caster."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.generate import RoomModel, simulate_run
from gslbench.datasets.simulator.geometry import point_segment_distance
from gslbench.datasets.rooms import load_rooms, parse_room
from gslbench.datasets.simulator.sonar import N_SECTORS, RoomGeometry, cone_offsets, map_points, ring_offsets, ring_ranges
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec, SonarSpec

ROOMS = load_rooms()
BY_NAME = {r.name: r for r in ROOMS}


def _ray_hit(ox, oy, dx, dy, seg):
    """Plain ray-segment intersection: distance along the ray, or None."""
    x0, y0, x1, y1 = seg
    ex, ey = x1 - x0, y1 - y0
    den = dx * ey - dy * ex
    if den == 0:
        return None
    t = ((x0 - ox) * ey - (y0 - oy) * ex) / den
    u = ((x0 - ox) * dy - (y0 - oy) * dx) / den
    return t if t > 1e-12 and 0 <= u <= 1 else None


def reference_range(pose, axis_rel, cone, room, cutoff_deg, min_range, max_range):
    """Brute force: every sub-ray against every edge, every corner against every edge."""
    ox, oy, th = pose
    axis = th + axis_rel
    segs = room.segments()
    best = math.inf
    for c in cone:
        a = axis + c
        dx, dy = math.cos(a), math.sin(a)
        hits = [(t, s) for s in segs if (t := _ray_hit(ox, oy, dx, dy, s)) is not None]
        if hits:
            t, s = min(hits, key=lambda h: h[0])
            ex, ey = s[2] - s[0], s[3] - s[1]
            cos_inc = abs(dx * -ey + dy * ex) / math.hypot(ex, ey)  # |ray . unit normal|
            if cos_inc >= math.cos(math.radians(cutoff_deg)):
                best = min(best, t)
    half = max(abs(cone[0]), abs(cone[-1]))
    if half > 0:
        for vx, vy in room.vertices():
            d = math.hypot(vx - ox, vy - oy)
            off = abs((math.atan2(vy - oy, vx - ox) - axis + math.pi) % (2 * math.pi) - math.pi)
            if off > half + 1e-12 or d >= best:
                continue
            dx, dy = (vx - ox) / d, (vy - oy) / d
            own = lambda s: (s[0] == vx and s[1] == vy) or (s[2] == vx and s[3] == vy)  # noqa: E731
            blocked = any((t := _ray_hit(ox, oy, dx, dy, s)) is not None and t < d for s in segs if not own(s))
            if not blocked:
                best = d
    return best if min_range <= best <= max_range else math.nan


def _poses(room, n, seed):
    """Actual poses of an uncorrupted run, with random headings."""
    model = RoomModel(room, 0.25)
    run = simulate_run(model, stream_keys(seed, 0, 0, 0), Corruption(), DatasetSpec())
    rng = np.random.default_rng(seed)
    poses = run.poses_true[rng.choice(len(run.poses_true), size=min(n, len(run.poses_true)), replace=False)].copy()
    poses[:, 2] = rng.uniform(-np.pi, np.pi, len(poses))
    return poses


def _kernel(room, poses, sonar: SonarSpec, n_sectors=N_SECTORS):
    g = RoomGeometry.from_polygons(room.polygons())
    ring = ring_offsets(sonar.transducers)
    cone = cone_offsets(sonar.beam_deg, sonar.sub_rays)
    ranges, _ = ring_ranges(poses, ring, cone, g.segs, g.normals, g.seg_vertex, g.verts,
                            np.radians(sonar.incidence_cutoff_deg), sonar.min_range, sonar.max_range, n_sectors)
    return ranges, ring, cone


@pytest.mark.parametrize("name", ["lecture-room", "l-shaped", "storage", "corridor-junction"])
def test_cone_ranges_match_brute_force(name):
    room = BY_NAME[name]
    sonar = SonarSpec()
    poses = _poses(room, 12, seed=3)
    ranges, ring, cone = _kernel(room, poses, sonar)
    for f, pose in enumerate(poses):
        for i, axis in enumerate(ring):
            ref = reference_range(pose, axis, cone, room, sonar.incidence_cutoff_deg, sonar.min_range, sonar.max_range)
            assert (math.isnan(ref) and math.isnan(ranges[f, i])) or ranges[f, i] == pytest.approx(ref, abs=1e-9), (f, i)


def test_culling_sector_count_does_not_change_ranges():
    room = BY_NAME["lecture-room"]
    poses = _poses(room, 40, seed=5)
    a, _, _ = _kernel(room, poses, SonarSpec(), n_sectors=1)
    b, _, _ = _kernel(room, poses, SonarSpec(), n_sectors=97)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", [r.name for r in ROOMS])
def test_zero_width_beam_points_lie_on_edges(name):
    """With beam_deg = 0 and no corruption every mapped point is an edge hit (within 1 cm)."""
    room = BY_NAME[name]
    spec = DatasetSpec(sonar=SonarSpec(beam_deg=0.0))
    run = simulate_run(RoomModel(room, 0.25), stream_keys(1, 1, 0, 0), Corruption(), spec)
    assert len(run.points) > 100
    # the lost robot's frame starts at (0, 0); without corruption it is the room frame shifted
    heading_error = (run.poses_dr[:, 2] - run.poses_true[:, 2] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(heading_error, 0.0, atol=1e-9)
    in_room = run.points - run.poses_dr[0, :2] + run.poses_true[0, :2]
    dist = point_segment_distance(in_room, room.segments()).min(axis=1)
    assert dist.max() < 0.01


def test_cone_points_lie_within_the_cone_geometry_bound():
    """An echo from a surface point P at range R, at most half the cone off the axis, is mapped
    on the axis at R: the point is within 2 R sin(half / 2) of P, hence of some edge. Corner
    echoes from the cone's sides do leave the walls (the sonar arcs of the paper's figure 1)."""
    room = BY_NAME["office-a"]
    run = simulate_run(RoomModel(room, 0.25), stream_keys(1, 1, 0, 0), Corruption(), DatasetSpec())
    in_room = run.points - run.poses_dr[0, :2] + run.poses_true[0, :2]
    dist = point_segment_distance(in_room, room.segments()).min(axis=1)
    bound = 2 * run.calc * np.sin(np.radians(SonarSpec().beam_deg) / 4)
    assert np.all(dist <= bound + 1e-9)
    assert np.mean(dist > 0.1) > 0.05


SQUARE = parse_room('{"name": "sq", "boundary": [[0, 0], [4, 0], [4, 4], [0, 4]]}', "sq.json")


def _single(pose, sonar):
    ranges, _, _ = _kernel(SQUARE, np.array([pose], dtype=float), sonar)
    return ranges[0, 0]


def test_incidence_cutoff_on_a_single_ray():
    # at (2, 1) looking 45 degrees down-right: the wall y = 0 is met 45 degrees off its normal
    pose = (2.0, 1.0, -np.pi / 4)
    assert np.isnan(_single(pose, SonarSpec(transducers=1, beam_deg=0, incidence_cutoff_deg=40)))
    assert _single(pose, SonarSpec(transducers=1, beam_deg=0, incidence_cutoff_deg=50)) == pytest.approx(np.sqrt(2))
    # straight at the wall: echo at the perpendicular distance
    assert _single((2.0, 1.0, -np.pi / 2), SonarSpec(transducers=1, beam_deg=0)) == pytest.approx(1.0)


def test_corner_echoes_within_the_cone_only():
    # from (1, 1) the corner (0, 0) lies at bearing 225 degrees, distance sqrt(2);
    # the walls are 45 degrees off normal, beyond the 40 degree cutoff
    for axis_deg, expect in ((225 + 14, np.sqrt(2)), (225 + 16, np.nan)):
        # a 5 degree cutoff keeps the walls silent, so only the corner can echo
        got = _single((1.0, 1.0, np.radians(axis_deg)), SonarSpec(transducers=1, beam_deg=30, incidence_cutoff_deg=5))
        if np.isnan(expect):
            assert np.isnan(got) or got > np.sqrt(2) + 1e-6
        else:
            assert got == pytest.approx(expect)


def test_range_limits():
    # facing the wall x = 4 from x = 3.9: 0.1 m is below the 0.15 m minimum -> no point
    assert np.isnan(_single((3.9, 2.0, 0.0), SonarSpec(transducers=1, beam_deg=0)))
    # facing it from x = 0.5: 3.5 m, beyond a 3 m maximum
    assert np.isnan(_single((0.5, 2.0, 0.0), SonarSpec(transducers=1, beam_deg=0, max_range=3.0)))
    assert _single((0.5, 2.0, 0.0), SonarSpec(transducers=1, beam_deg=0, max_range=4.0)) == pytest.approx(3.5)
    room = BY_NAME["lecture-room"]
    ranges, _, _ = _kernel(room, _poses(room, 30, seed=2), SonarSpec(max_range=4.0))
    ok = ranges[~np.isnan(ranges)]
    assert len(ok) > 100 and ok.max() <= 4.0 and ok.min() >= 0.15


def test_mapping_uses_dead_reckoned_pose_and_axis():
    ranges = np.array([[1.0, np.nan, 2.0, np.nan]])
    poses_dr = np.array([[1.0, 2.0, np.pi / 2]])
    ring = ring_offsets(4)
    poses_true = np.array([[5.0, 5.0, 0.0]])
    pts, pts_true, pose_idx, sensed, calc, tr = map_points(ranges, poses_true, poses_dr, ring, 0.0, np.uint64(7))
    np.testing.assert_allclose(pts, [[1.0, 3.0], [1.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(pts_true, [[6.0, 5.0], [3.0, 5.0]], atol=1e-12)
    np.testing.assert_array_equal(tr, [0, 2])
    np.testing.assert_array_equal(pose_idx, [0, 0])
    np.testing.assert_allclose(sensed, calc)


def test_sensed_ranges_within_corruption_and_gaussian_like():
    room = BY_NAME["workshop"]
    c_s = 0.15
    spec = DatasetSpec()
    sensed, calc = [], []
    for k in range(6):
        run = simulate_run(RoomModel(room, 0.25), stream_keys(0, 1, 8, k), Corruption(sonar=c_s), spec)
        sensed.append(run.sensed)
        calc.append(run.calc)
    e = np.concatenate(sensed) / np.concatenate(calc) - 1.0
    assert len(e) > 5000
    assert e.min() >= -c_s - 1e-12 and e.max() <= c_s + 1e-12
    # 6-sigma Gaussian: sigma = C/3, about 68 % within one sigma (uniform would give 33 %)
    within = np.mean(np.abs(e) <= c_s / 3)
    assert 0.64 < within < 0.72
    assert np.std(e) == pytest.approx(0.9866 * c_s / 3, rel=0.05)
