"""The culled sonar kernel gives the ranges of a plain scan of every edge and corner, bit for bit."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from building_maps import px, two_offices, write_building

from gslbench.benchmark.perf.sector_kernel import sector_ring_ranges
from gslbench.datasets.buildings.building import load_building
from gslbench.datasets.buildings.simulate import BuildingRoomModel
from gslbench.datasets.rooms import load_rooms
from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.generate import RoomModel
from gslbench.datasets.simulator.robot import explore
from gslbench.datasets.simulator.sonar import N_SECTORS, cone_offsets, ring_offsets, ring_ranges

pytestmark = pytest.mark.slow  # compiles a reference kernel: about 10 s

RING, CONE = ring_offsets(24), cone_offsets(30.0, 7)
CUTOFF, MIN_RANGE, MAX_RANGE = np.radians(40.0), 0.15, 10.7


@numba.njit
def _first_hit(ox, oy, dx, dy, segs, skip_a, skip_b, limit, max_range):
    """Every edge in index order: the nearest one the unit ray meets closer than ``limit``."""
    best_t, best_s = limit, -1
    for s in range(segs.shape[0]):
        if s == skip_a or s == skip_b:
            continue
        ax, ay = segs[s, 0] - ox, segs[s, 1] - oy
        ex, ey = segs[s, 2] - segs[s, 0], segs[s, 3] - segs[s, 1]
        c = min(1.0, max(0.0, -(ax * ex + ay * ey) / (ex * ex + ey * ey)))
        near = np.hypot(ax + c * ex, ay + c * ey)  # the edge's distance from the origin
        if near > max_range or near >= best_t:
            continue
        denom = dx * ey - dy * ex
        if denom == 0.0:
            continue
        tn, un = ax * ey - ay * ex, ax * dy - ay * dx
        if denom < 0.0:
            denom, tn, un = -denom, -tn, -un
        if un < 0.0 or un > denom or tn <= 1e-12 * denom or tn >= best_t * denom:
            continue
        best_t, best_s = tn / denom, s
    return (best_t, best_s) if best_s >= 0 else (np.inf, -1)


@numba.njit
def _reference(poses, ring, cone, segs, normals, seg_vertex, verts, cutoff, min_range, max_range):
    """The echo model of :mod:`gslbench.datasets.simulator.sonar` with no culling at all."""
    half = max(abs(cone[0]), abs(cone[-1]))
    out = np.full((poses.shape[0], ring.shape[0]), np.nan)
    own = np.full((verts.shape[0], 2), -1, dtype=np.int64)  # the two edges ending at each corner
    for s in range(segs.shape[0]):
        for e in range(2):
            own[seg_vertex[s, e], 0 if own[seg_vertex[s, e], 0] < 0 else 1] = s
    for f in range(poses.shape[0]):
        ox, oy, h = poses[f, 0], poses[f, 1], poses[f, 2]
        best = np.full(ring.shape[0], np.inf)
        for i in range(ring.shape[0]):  # specular: the nearest sub-ray hit within the cut-off
            for j in range(cone.shape[0]):
                a = ring[i] + cone[j]
                c, s_ = np.cos(a), np.sin(a)
                dx, dy = c * np.cos(h) - s_ * np.sin(h), s_ * np.cos(h) + c * np.sin(h)
                t, s = _first_hit(ox, oy, dx, dy, segs, -1, -1, min(best[i], max_range * (1.0 + 1e-9)), max_range)
                if s >= 0 and abs(dx * normals[s, 0] + dy * normals[s, 1]) >= np.cos(cutoff):
                    best[i] = t
        for v in range(verts.shape[0]):  # corners: in range, in a cone, in line of sight
            vx, vy = verts[v, 0] - ox, verts[v, 1] - oy
            d = np.hypot(vx, vy)
            if d < min_range or d > max_range or half == 0.0:
                continue
            bearing = (np.arctan2(vy, vx) - h) % (2.0 * np.pi)
            inside = np.zeros(ring.shape[0], dtype=np.bool_)
            for i in range(ring.shape[0]):
                off = bearing - ring[i]
                off = off - 2.0 * np.pi if off > np.pi else (off + 2.0 * np.pi if off < -np.pi else off)
                inside[i] = abs(off) <= half + 1e-12 and d < best[i]
            if inside.any() and _first_hit(ox, oy, vx / d, vy / d, segs, own[v, 0], own[v, 1], d, max_range)[1] < 0:
                best[inside] = d
        for i in range(ring.shape[0]):
            if min_range <= best[i] <= max_range:
                out[f, i] = best[i]
    return out


def _poses(space, runs: int) -> np.ndarray:
    return np.vstack([
        explore(space.free, space.cells, space.x0, space.y0, space.cell, stream_keys(7, 0, 0, k), 8, 1.0, 0.5,
                np.radians(9.0), 0.05, 0.0)[0]
        for k in range(runs)
    ])


def _assert_exact(model, runs: int = 4) -> None:
    g, poses = model.geometry, _poses(model.space, runs)
    args = (poses, RING, CONE, g.segs, g.normals, g.seg_vertex, g.verts, CUTOFF, MIN_RANGE, MAX_RANGE)
    fast, rays = ring_ranges(*args, N_SECTORS)
    reference = _reference(*args)
    assert np.isfinite(fast).sum() > 0.5 * fast.size  # the rooms echo: a real comparison
    assert np.array_equal(fast, reference, equal_nan=True)  # bit for bit, NaN where no echo
    old, old_rays = sector_ring_ranges(*args, N_SECTORS)
    assert np.array_equal(fast, old, equal_nan=True) and rays == old_rays  # the previous kernel: same rays cast


@pytest.fixture(scope="module")
def offices(tmp_path_factory):
    rooms, occ = two_offices()
    furnished = occ.copy()
    furnished[px(3.5) : px(4.5), px(1.0) : px(3.0)] = 211  # a table
    furnished[px(1.0) : px(1.6), px(8.0) : px(8.6)] = 150  # a cupboard in the second office
    return load_building(write_building(tmp_path_factory.mktemp("raycast") / "offices", rooms, occ, furnished))


@pytest.mark.parametrize("doors", ["closed", "open"])
@pytest.mark.parametrize("furnished", [False, True])
def test_building_rooms_match_the_plain_scan(offices, doors, furnished):
    for room in offices.rooms:
        _assert_exact(BuildingRoomModel(offices, room, 0.25, doors, furnished, MAX_RANGE))


def test_polygon_rooms_match_the_plain_scan():
    for room in load_rooms()[:4]:
        _assert_exact(RoomModel(room, 0.25), runs=2)
