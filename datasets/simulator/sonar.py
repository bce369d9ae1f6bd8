"""The sonar ring: physically plausible echoes, range limits, noise and mapping (paper §2.2).

Echo model (after Kuc [24], Barshan & Kuc [1] and the Polaroid 6500 data [33]):

* each transducer's beam is a cone of ``beam_deg`` (default 30 degrees full width), sampled
  by ``sub_rays`` rays (one ray on the axis when ``beam_deg`` is 0);
* a sub-ray stops at the first wall or obstacle edge it meets; that *specular* surface echoes
  only if the sub-ray meets it within ``incidence_cutoff_deg`` of its normal (otherwise the
  sound is reflected away and the sub-ray returns nothing);
* corners (every polygon vertex, concave or convex) scatter sound back from any direction:
  a corner echoes if it lies inside the cone and in line of sight of the transducer. Corners
  are tested exactly (their bearing against the cone), not by sub-ray sampling;
* the transducer reports the nearest echo; none, or one outside the Polaroid range
  [``min_range``, ``max_range``] = [0.15, 10.7] m, gives no point;
* R_sens = R_calc * (1 + e), e a 6-sigma error of range C_s (§2.2.1);
* the point is mapped on the transducer axis at R_sens from the *dead-reckoned* pose (§2.2).

The transducers sit at the robot's centre, evenly spaced from its heading.

Speed: one compiled kernel per run loops over firings. Edges farther than ``max_range`` from
the box around the run's firings are dropped once. Per firing it computes each remaining
edge's distance (a squared-distance test first), bins each edge in range into the angular
sectors it covers as seen from the robot (sectors of the diamond angle, a monotone stand-in
for the bearing without a trigonometric call), and casts each ray only against the edges of
its sector, skipping those farther than the best hit so far. A corner's line of sight is
tested only when it lies in a cone that has no nearer echo yet (it could change nothing
otherwise); corners farther than every cone covering their sector are skipped before their
exact bearing is computed. The culling changes which edges are tested, never the arithmetic
of a test, so the ranges are those of a plain scan (``tests/test_raycast_exact.py``). Rays
per second count every sub-ray and every corner line-of-sight ray cast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from gslbench.datasets.simulator.corruption import six_sigma, stream_uniform

#: angular sectors for the per-firing edge culling (measured: see ``gslbench perf simulator``)
N_SECTORS = 64
#: mixed into the sonar stream key for the fault draws, so that the noise draws stay as they are
FAULT_SALT = np.uint64(0x5DEECE66D)


@dataclass(frozen=True)
class RoomGeometry:
    """A room flattened for the kernels.

    Attributes
    ----------
    segs : ndarray of shape (n_segments, 4)
        Edges ``x0, y0, x1, y1``.
    normals : ndarray of shape (n_segments, 2)
        Unit normals of the edges.
    seg_vertex : ndarray of shape (n_segments, 2), int64
        Indices into ``verts`` of each edge's two ends.
    verts : ndarray of shape (n_vertices, 2)
        Corners.
    """

    segs: np.ndarray
    normals: np.ndarray
    seg_vertex: np.ndarray
    verts: np.ndarray

    @classmethod
    def from_polygons(cls, polygons: list[np.ndarray]) -> "RoomGeometry":
        """Geometry of a boundary polygon and obstacle polygons."""
        verts = np.vstack(polygons).astype(np.float64)
        seg_vertex, start = [], 0
        for p in polygons:
            idx = np.arange(len(p)) + start
            seg_vertex.append(np.column_stack([idx, np.roll(idx, -1)]))
            start += len(p)
        sv = np.vstack(seg_vertex).astype(np.int64)
        segs = np.hstack([verts[sv[:, 0]], verts[sv[:, 1]]])
        d = segs[:, 2:] - segs[:, :2]
        normals = np.column_stack([-d[:, 1], d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
        return cls(segs, normals, sv, verts)


def ring_offsets(transducers: int) -> np.ndarray:
    """Bearing of each transducer axis relative to the robot heading, shape (transducers,)."""
    return 2.0 * np.pi * np.arange(transducers) / transducers


def cone_offsets(beam_deg: float, sub_rays: int) -> np.ndarray:
    """Bearings of the sub-rays relative to the axis, evenly spread over the cone."""
    if beam_deg == 0 or sub_rays == 1:
        return np.zeros(1)
    half = np.radians(beam_deg) / 2.0
    return np.linspace(-half, half, sub_rays)


@numba.njit(cache=True, inline="always")
def _diamond(x, y):
    """Diamond angle of the vector (x, y): in [0, 4), increasing with its bearing (0 along +x)."""
    if y >= 0.0:
        return y / (x + y) if x >= 0.0 else 1.0 - x / (-x + y)
    return 2.0 - y / (-x - y) if x < 0.0 else 3.0 + x / (x - y)


@numba.njit(cache=True, inline="always")
def _in_cone(bearing, centre, half, two_pi):
    """Whether ``bearing`` lies within ``half`` of a cone's ``centre`` (the offset wrapped to (-pi, pi])."""
    off = bearing - centre
    if off > np.pi:
        off -= two_pi
    elif off < -np.pi:
        off += two_pi
    return abs(off) <= half + 1e-12


@numba.njit(cache=True, inline="always")
def _sector(p, per_unit, n_sectors):
    """The sector of diamond angle ``p`` (taken modulo 4; ``p`` within one turn of [0, 4))."""
    if p < 0.0:
        p += 4.0
    elif p >= 4.0:
        p -= 4.0
    return min(int(p * per_unit), n_sectors - 1)


@numba.njit(cache=True)
def _nearest(ox, oy, dx, dy, segs, dmin, items, q, count, skip_a, skip_b, limit):
    """Nearest edge hit closer than ``limit`` along a unit ray, among ``items[q, :count]``.

    Edges whose distance from the origin (``dmin``) is no less than the best hit so far are
    skipped without an intersection test. Edges ``skip_a`` and ``skip_b`` are ignored.
    Returns ``(t, edge)``, ``(inf, -1)`` if none.
    """
    best_t, best_s = limit, -1
    for k in range(count):
        s = items[q, k]
        if dmin[s] >= best_t:  # cannot be nearer than the best hit so far
            continue
        if s == skip_a or s == skip_b:
            continue
        ex, ey = segs[s, 2] - segs[s, 0], segs[s, 3] - segs[s, 1]
        denom = dx * ey - dy * ex
        if denom == 0.0:
            continue
        wx, wy = segs[s, 0] - ox, segs[s, 1] - oy
        tn = wx * ey - wy * ex
        un = wx * dy - wy * dx
        if denom < 0.0:
            denom, tn, un = -denom, -tn, -un
        # hit when 0 <= u <= 1 and 0 < t < best_t, with t = tn / denom, u = un / denom
        if un < 0.0 or un > denom or tn <= 1e-12 * denom or tn >= best_t * denom:
            continue
        best_t, best_s = tn / denom, s
    if best_s < 0:
        return np.inf, -1
    return best_t, best_s


@numba.njit(cache=True)
def ring_ranges(poses, ring, cone, segs, normals, seg_vertex, verts, cutoff_rad, min_range, max_range, n_sectors):
    """True ranges R_calc of every transducer at every firing (NaN: no echo in range).

    Parameters
    ----------
    poses : ndarray of shape (n_firings, 3)
        Actual x, y, heading of each firing.
    ring : ndarray of shape (n_transducers,)
        Axis bearings relative to the heading, in [0, 2 pi).
    cone : ndarray of shape (n_sub,)
        Sub-ray bearings relative to the axis (their extreme values are the cone's edges).
    segs, normals, seg_vertex, verts
        :class:`RoomGeometry` arrays.
    cutoff_rad : float
        Incidence-angle cutoff of specular echoes.
    min_range, max_range : float
    n_sectors : int
        Sectors of the edge and corner culling (equal steps of the diamond angle).

    Returns
    -------
    ranges : ndarray of shape (n_firings, n_transducers)
    rays : int
        Rays cast (sub-rays plus corner line-of-sight rays).
    """
    n_f, n_t, n_sub = poses.shape[0], ring.shape[0], cone.shape[0]
    n_s, n_v = segs.shape[0], verts.shape[0]
    half = max(abs(cone[0]), abs(cone[-1]))
    cos_cut = np.cos(cutoff_rad)
    two_pi = 2.0 * np.pi
    per_unit = n_sectors / 4.0  # sectors per diamond-angle unit
    pad = 1e-9  # diamond-angle units: far above rounding and the bearing test's 1e-12 rad
    far2 = (max_range * (1.0 + 1e-6)) ** 2  # squared distances surely beyond max_range
    out = np.full((n_f, n_t), np.nan)
    # sub-ray bearings relative to the heading, and the cones' edges, as unit vectors
    n_r = n_t * n_sub
    rel_c = np.empty(n_r)
    rel_s = np.empty(n_r)
    for i in range(n_t):
        for j in range(n_sub):
            a = ring[i] + cone[j]
            rel_c[i * n_sub + j] = np.cos(a)
            rel_s[i * n_sub + j] = np.sin(a)
    edge_c = np.empty((n_t, 2))
    edge_s = np.empty((n_t, 2))
    for i in range(n_t):
        edge_c[i, 0], edge_s[i, 0] = np.cos(ring[i] - half), np.sin(ring[i] - half)
        edge_c[i, 1], edge_s[i, 1] = np.cos(ring[i] + half), np.sin(ring[i] + half)
    sec_count = np.zeros(n_sectors, dtype=np.int64)
    sec_items = np.empty((n_sectors, n_s), dtype=np.int64)
    sec_bound = np.empty(n_sectors)  # per sector: the largest echo distance of a cone covering it
    sec_cones = np.empty((n_sectors, n_t), dtype=np.int64)  # ... and those cones
    sec_n_cones = np.zeros(n_sectors, dtype=np.int64)
    dmin = np.empty(n_s)
    v_dia = np.empty(n_v)
    v_stamp = np.full(n_v, -1, dtype=np.int64)  # the firing whose diamond angle v_dia holds
    best = np.empty(n_t)
    v_first = np.full(n_v, -1, dtype=np.int64)  # the two edges ending at each vertex
    v_second = np.full(n_v, -1, dtype=np.int64)
    for s in range(n_s):
        for e in range(2):
            v = seg_vertex[s, e]
            if v_first[v] < 0:
                v_first[v] = s
            else:
                v_second[v] = s
    # edges beyond range of the box around every firing of the call are never in range
    active = np.empty(n_s, dtype=np.int64)
    n_active = 0
    if n_f > 0:
        px0, px1, py0, py1 = poses[:, 0].min(), poses[:, 0].max(), poses[:, 1].min(), poses[:, 1].max()
        for s in range(n_s):
            gx = max(0.0, min(segs[s, 0], segs[s, 2]) - px1, px0 - max(segs[s, 0], segs[s, 2]))
            gy = max(0.0, min(segs[s, 1], segs[s, 3]) - py1, py0 - max(segs[s, 1], segs[s, 3]))
            if gx * gx + gy * gy <= far2:
                active[n_active] = s
                n_active += 1
    rays = 0
    for f in range(n_f):
        ox, oy, heading = poses[f, 0], poses[f, 1], poses[f, 2]
        ch, sh = np.cos(heading), np.sin(heading)
        # bin every edge in range into the sectors its angular extent covers
        sec_count[:] = 0
        for k in range(n_active):
            s = active[k]
            ax, ay = segs[s, 0] - ox, segs[s, 1] - oy
            ex, ey = segs[s, 2] - segs[s, 0], segs[s, 3] - segs[s, 1]
            t = min(1.0, max(0.0, -(ax * ex + ay * ey) / (ex * ex + ey * ey)))
            cx, cy = ax + t * ex, ay + t * ey
            if cx * cx + cy * cy > far2:  # surely beyond range (dmin is then never read)
                continue
            dmin[s] = np.hypot(cx, cy)
            if dmin[s] > max_range:  # beyond range: neither its echo nor its shadow can matter
                continue
            va, vb = seg_vertex[s, 0], seg_vertex[s, 1]
            for v in (va, vb):
                if v_stamp[v] != f:
                    v_dia[v] = _diamond(verts[v, 0] - ox, verts[v, 1] - oy)
                    v_stamp[v] = f
            # the edge subtends less than a half turn: from a to b counterclockwise when a x b >= 0
            bx, by = segs[s, 2] - ox, segs[s, 3] - oy
            lo, hi = (v_dia[va], v_dia[vb]) if ax * by - ay * bx >= 0.0 else (v_dia[vb], v_dia[va])
            k0, k1 = _sector(lo - pad, per_unit, n_sectors), _sector(hi + pad, per_unit, n_sectors)
            q = k0
            while True:
                sec_items[q, sec_count[q]] = s
                sec_count[q] += 1
                if q == k1:
                    break
                q = q + 1 if q + 1 < n_sectors else 0
        # specular echoes: nearest valid sub-ray of each beam
        for i in range(n_t):
            b = np.inf
            reach = max_range * (1.0 + 1e-9)  # hits beyond the range are no echo either way
            for j in range(n_sub):
                r = i * n_sub + j
                dx, dy = rel_c[r] * ch - rel_s[r] * sh, rel_s[r] * ch + rel_c[r] * sh
                q = min(int(_diamond(dx, dy) * per_unit), n_sectors - 1)
                t, s = _nearest(ox, oy, dx, dy, segs, dmin, sec_items, q, sec_count[q], -1, -1, min(b, reach))
                rays += 1
                if s >= 0 and abs(dx * normals[s, 0] + dy * normals[s, 1]) >= cos_cut:
                    b = t
            best[i] = b
        # corners: in range, in line of sight (its own two edges cannot hide it), inside a cone
        if half > 0.0:
            # a corner can only shorten a cone that contains it: skip, before its exact bearing,
            # a corner no nearer than every cone covering its sector (best only shrinks below)
            sec_bound[:] = 0.0
            sec_n_cones[:] = 0
            for i in range(n_t):
                lo = _diamond(edge_c[i, 0] * ch - edge_s[i, 0] * sh, edge_s[i, 0] * ch + edge_c[i, 0] * sh) - pad
                hi = _diamond(edge_c[i, 1] * ch - edge_s[i, 1] * sh, edge_s[i, 1] * ch + edge_c[i, 1] * sh) + pad
                k0, k1 = _sector(lo, per_unit, n_sectors), _sector(hi, per_unit, n_sectors)
                q = k0
                while True:
                    sec_bound[q] = max(sec_bound[q], best[i])
                    sec_cones[q, sec_n_cones[q]] = i
                    sec_n_cones[q] += 1
                    if q == k1:
                        break
                    q = q + 1 if q + 1 < n_sectors else 0
            for v in range(n_v):
                vx, vy = verts[v, 0] - ox, verts[v, 1] - oy
                d2 = vx * vx + vy * vy
                if d2 > far2:
                    continue
                q = min(int(_diamond(vx, vy) * per_unit), n_sectors - 1)
                if d2 >= sec_bound[q] * sec_bound[q] * (1.0 + 1e-6):
                    continue
                d = np.hypot(vx, vy)
                if d < min_range or d > max_range:
                    continue
                # the corner matters only to cones that contain it and have no nearer echo yet:
                # test its line of sight only then (the result is the same, with fewer rays)
                bearing = (np.arctan2(vy, vx) - heading) % two_pi  # in [0, 2 pi), as the ring
                wanted = False
                for c in range(sec_n_cones[q]):  # the cones covering its sector: no other can contain it
                    i = sec_cones[q, c]
                    if _in_cone(bearing, ring[i], half, two_pi) and d < best[i]:
                        wanted = True
                        break
                if not wanted:
                    continue
                dx, dy = vx / d, vy / d
                t, _ = _nearest(ox, oy, dx, dy, segs, dmin, sec_items, q, sec_count[q], v_first[v], v_second[v], d)
                rays += 1
                if t != np.inf:
                    continue
                for c in range(sec_n_cones[q]):
                    i = sec_cones[q, c]
                    if _in_cone(bearing, ring[i], half, two_pi) and d < best[i]:
                        best[i] = d
        for i in range(n_t):
            if min_range <= best[i] <= max_range:
                out[f, i] = best[i]
    return out, rays


@numba.njit(cache=True)
def map_points(ranges, poses_true, poses_dr, ring, c_sonar, key):
    """Corrupt the ranges and map them from the dead-reckoned poses (§2.2, §2.2.1).

    Parameters
    ----------
    ranges : ndarray of shape (n_firings, n_transducers)
        R_calc, NaN where no echo.
    poses_true, poses_dr : ndarray of shape (n_firings, 3)
        Actual and dead-reckoned poses of the firings.
    ring : ndarray of shape (n_transducers,)
    c_sonar : float
        C_s.
    key : uint64
        Sonar noise stream: draw ``f * n_transducers + i`` corrupts transducer i of firing f.

    Returns
    -------
    points : ndarray of shape (n_points, 2)
        Mapped points: dead-reckoned pose, R_sens on the axis.
    points_true : ndarray of shape (n_points, 2)
        The same echoes without corruption: actual pose, R_calc on the axis.
    point_pose : ndarray of shape (n_points,)
        Firing (row of the pose arrays) of each point.
    sensed, calc : ndarray of shape (n_points,)
        R_sens and R_calc of each point.
    transducer : ndarray of shape (n_points,)
    """
    n_f, n_t = ranges.shape
    n = 0
    for f in range(n_f):
        for i in range(n_t):
            if not np.isnan(ranges[f, i]):
                n += 1
    points = np.empty((n, 2))
    points_true = np.empty((n, 2))
    point_pose = np.empty(n, dtype=np.int64)
    sensed = np.empty(n)
    calc = np.empty(n)
    transducer = np.empty(n, dtype=np.int64)
    k = 0
    for f in range(n_f):
        for i in range(n_t):
            r = ranges[f, i]
            if np.isnan(r):
                continue
            rs = r * (1.0 + six_sigma(c_sonar, key, f * n_t + i))
            a = poses_dr[f, 2] + ring[i]
            points[k, 0] = poses_dr[f, 0] + rs * np.cos(a)
            points[k, 1] = poses_dr[f, 1] + rs * np.sin(a)
            a = poses_true[f, 2] + ring[i]
            points_true[k, 0] = poses_true[f, 0] + r * np.cos(a)
            points_true[k, 1] = poses_true[f, 1] + r * np.sin(a)
            point_pose[k], sensed[k], calc[k], transducer[k] = f, rs, r, i
            k += 1
    return points, points_true, point_pose, sensed, calc, transducer


@numba.njit(cache=True)
def sensor_faults(ranges, dropout_rate, false_echo_rate, key, min_range, max_range):
    """A real ring's faults applied to the true ranges R_calc (``[dataset.sonar]`` options).

    * *Dropout* (probability ``dropout_rate`` per reading that has an echo): the echo is lost
      and the Polaroid reports its maximum range, i.e. no point is mapped (NaN).
    * *False echo* (probability ``false_echo_rate`` per reading, echo or not): crosstalk from
      another transducer or an early multipath return makes the reading short: its range is
      uniform in [``min_range``, R], R the reading's true range (``max_range`` if it had no
      echo). It then gets the sonar corruption like any reading. It takes precedence over a
      dropout of the same reading.

    Draws ``3 * (f * n_transducers + i) + {0, 1, 2}`` of the stream ``key ^ FAULT_SALT`` decide
    reading i of firing f, so the noise draws of :func:`map_points` are untouched.

    Parameters
    ----------
    ranges : ndarray of shape (n_firings, n_transducers)
        R_calc, NaN where no echo.
    dropout_rate, false_echo_rate : float
        Probabilities in [0, 1].
    key : uint64
        The set's sonar stream key.
    min_range, max_range : float

    Returns
    -------
    ndarray of shape (n_firings, n_transducers)
    """
    n_f, n_t = ranges.shape
    out = ranges.copy()
    k = key ^ FAULT_SALT
    for f in range(n_f):
        for i in range(n_t):
            d = 3 * (f * n_t + i)
            r = ranges[f, i]
            if false_echo_rate > 0.0 and stream_uniform(k, d + 1) < false_echo_rate:
                top = max_range if np.isnan(r) else r
                out[f, i] = min_range + (top - min_range) * stream_uniform(k, d + 2)
            elif dropout_rate > 0.0 and not np.isnan(r) and stream_uniform(k, d) < dropout_rate:
                out[f, i] = np.nan
    return out
