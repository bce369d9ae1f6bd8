"""The sonar kernel before the per-firing culling of issue 13: the speed baseline of ``gslbench perf simulator``.

A verbatim copy of :func:`gslbench.datasets.simulator.sonar.ring_ranges` as it was before it
learnt to skip out-of-range vertices and corners that no cone can take (same arguments, same
results, bit for bit: ``tests/test_raycast_exact.py`` checks it). It is kept only so that the
perf command can time old and new side by side in one run; nothing else calls it.
"""

from __future__ import annotations

import numba
import numpy as np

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
def sector_ring_ranges(poses, ring, cone, segs, normals, seg_vertex, verts, cutoff_rad, min_range, max_range, n_sectors):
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
        Angular sectors of the edge culling.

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
    per_rad = n_sectors / two_pi
    pad = 1e-9
    out = np.full((n_f, n_t), np.nan)
    # sub-ray bearings relative to the heading: unit vectors and sector offsets (made >= 0)
    n_r = n_t * n_sub
    rel_c = np.empty(n_r)
    rel_s = np.empty(n_r)
    rel_sec = np.empty(n_r)
    for i in range(n_t):
        for j in range(n_sub):
            a = ring[i] + cone[j]
            rel_c[i * n_sub + j] = np.cos(a)
            rel_s[i * n_sub + j] = np.sin(a)
            rel_sec[i * n_sub + j] = (a % two_pi) * per_rad
    sec_count = np.zeros(n_sectors, dtype=np.int64)
    sec_items = np.empty((n_sectors, n_s), dtype=np.int64)
    dmin = np.empty(n_s)
    v_ang = np.empty(n_v)
    v_dist = np.empty(n_v)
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
    rays = 0
    for f in range(n_f):
        ox, oy, heading = poses[f, 0], poses[f, 1], poses[f, 2]
        ch, sh = np.cos(heading), np.sin(heading)
        h_sec = (heading % two_pi) * per_rad
        for v in range(n_v):
            vx, vy = verts[v, 0] - ox, verts[v, 1] - oy
            v_ang[v] = np.arctan2(vy, vx)
            v_dist[v] = np.hypot(vx, vy)
        for s in range(n_s):  # distance of each edge from the robot
            ax, ay = segs[s, 0] - ox, segs[s, 1] - oy
            ex, ey = segs[s, 2] - segs[s, 0], segs[s, 3] - segs[s, 1]
            t = min(1.0, max(0.0, -(ax * ex + ay * ey) / (ex * ex + ey * ey)))
            dmin[s] = np.hypot(ax + t * ex, ay + t * ey)
        # bin every edge into the sectors its angular extent covers
        sec_count[:] = 0
        for s in range(n_s):
            if dmin[s] > max_range:  # beyond range: neither its echo nor its shadow can matter
                continue
            a0, a1 = v_ang[seg_vertex[s, 0]], v_ang[seg_vertex[s, 1]]
            span = (a1 - a0 + np.pi) % two_pi - np.pi
            lo = a0 if span >= 0 else a1
            k0 = int(((lo - pad) % two_pi) * per_rad)
            k_n = int((abs(span) + 2 * pad) * per_rad) + 2
            for k in range(min(k_n, n_sectors)):
                q = (k0 + k) % n_sectors
                sec_items[q, sec_count[q]] = s
                sec_count[q] += 1
        # specular echoes: nearest valid sub-ray of each beam
        for i in range(n_t):
            b = np.inf
            reach = max_range * (1.0 + 1e-9)  # hits beyond the range are no echo either way
            for j in range(n_sub):
                r = i * n_sub + j
                dx, dy = rel_c[r] * ch - rel_s[r] * sh, rel_s[r] * ch + rel_c[r] * sh
                q = int(h_sec + rel_sec[r]) % n_sectors
                t, s = _nearest(ox, oy, dx, dy, segs, dmin, sec_items, q, sec_count[q], -1, -1, min(b, reach))
                rays += 1
                if s >= 0 and abs(dx * normals[s, 0] + dy * normals[s, 1]) >= cos_cut:
                    b = t
            best[i] = b
        # corners: in range, in line of sight (its own two edges cannot hide it), inside a cone
        if half > 0.0:
            for v in range(n_v):
                d = v_dist[v]
                if d < min_range or d > max_range:
                    continue
                # the corner matters only to cones that contain it and have no nearer echo yet:
                # test its line of sight only then (the result is the same, with fewer rays)
                bearing = (v_ang[v] - heading) % two_pi  # in [0, 2 pi), as the ring
                wanted = False
                for i in range(n_t):
                    off = bearing - ring[i]
                    if off > np.pi:
                        off -= two_pi
                    elif off < -np.pi:
                        off += two_pi
                    if abs(off) <= half + 1e-12 and d < best[i]:
                        wanted = True
                        break
                if not wanted:
                    continue
                q = int((v_ang[v] % two_pi) * per_rad) % n_sectors
                dx, dy = (verts[v, 0] - ox) / d, (verts[v, 1] - oy) / d
                t, _ = _nearest(ox, oy, dx, dy, segs, dmin, sec_items, q, sec_count[q], v_first[v], v_second[v], d)
                rays += 1
                if t != np.inf:
                    continue
                for i in range(n_t):
                    off = bearing - ring[i]
                    if off > np.pi:
                        off -= two_pi
                    elif off < -np.pi:
                        off += two_pi
                    if abs(off) <= half + 1e-12 and d < best[i]:
                        best[i] = d
        for i in range(n_t):
            if min_range <= best[i] <= max_range:
                out[f, i] = best[i]
    return out, rays
