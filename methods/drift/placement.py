"""The compiled recall kernel: every room's global candidates refined, chained and scored in one call.

:meth:`DriftMatchClassifier._align <gslbench.methods.drift.classifier.DriftMatchClassifier._align>`
places a run in every room's map: per room, each global candidate is refined (three rigid
stages), optionally chained per leg, and the placed run scored in the room's fine field. The
kernel it replaced (kept as the baseline in ``gslbench.benchmark.perf.recall_baseline``) did
this in Python, one compiled call per stage and a numpy pass per candidate; here it is one
compiled call per run over all rooms and candidates, with the same arithmetic in the same order
(the same compiled :func:`~gslbench.methods.drift.fields.chain_search` and
:func:`~gslbench.methods.drift.fields._sum_values`; :func:`rigid_search_rotated` is
:func:`~gslbench.methods.drift.fields.rigid_search` with each rotation of the points computed
once instead of once per shift and each point's cell once per shift coordinate, the same floats;
numpy's pairwise sum reproduced for the per-leg penalty), so that it returns the same scores to
the last bit. One saving is provably equivalent: a candidate equal to an earlier one of its room
(a room with fewer local maxima than ``candidates`` repeats its best) gives the same score, which
cannot beat the earlier one under the strict ``>``, so it is not refined again. ``docs/speed.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from gslbench.methods.drift.fields import Field, _sum_values, chain_search
from gslbench.methods.exact_sum import numpy_sum


@dataclass(frozen=True)
class PackedFields:
    """Fine fields of every room in one flat buffer, for the compiled kernel.

    Attributes
    ----------
    values : ndarray of shape (total cells,), float64
        Each room's ``Field.values``, row-major, one after the other.
    offsets : ndarray of shape (n_rooms,), int64
    shapes : ndarray of shape (n_rooms, 2), int64
        ``(ny, nx)`` of each field.
    geometry : ndarray of shape (n_rooms, 3), float64
        ``(x0, y0, 1 / cell)`` of each field.
    """

    values: np.ndarray
    offsets: np.ndarray
    shapes: np.ndarray
    geometry: np.ndarray

    @classmethod
    def pack(cls, fields: list[Field]) -> "PackedFields":
        """The fields in order (room ``r`` of the kernel is ``fields[r]``)."""
        sizes = np.array([f.values.size for f in fields], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        values = np.concatenate([np.ascontiguousarray(f.values, dtype=np.float64).ravel() for f in fields])
        shapes = np.array([f.values.shape for f in fields], dtype=np.int64).reshape(-1, 2)
        geometry = np.array([[f.x0, f.y0, 1.0 / f.cell] for f in fields], dtype=np.float64).reshape(-1, 3)
        return cls(values, offsets, shapes, geometry)


@numba.njit(cache=True)
def _distinct(v):
    """The distinct values of ``v`` in order of first appearance, and each entry's index among them."""
    values = np.empty(v.shape[0])
    index = np.empty(v.shape[0], dtype=np.int64)
    m = 0
    for i in range(v.shape[0]):
        found = -1
        for q in range(m):
            if values[q] == v[i]:
                found = q
                break
        if found < 0:
            values[m] = v[i]
            found = m
            m += 1
        index[i] = found
    return values[:m], index


@numba.njit(cache=True)
def _cells(u, t, lo, inv_h, n_cells, scale, out):
    """``out[k] = floor((u[k] + t - lo) * inv_h) * scale`` where that cell lies on ``[0, n_cells)``, else -1.

    ``fields._sum_values`` finds a point's cell as ``floor((x - x0) * inv_h)`` with
    ``x = (c px - s py) + tx``: with ``u`` the rotated part, the same floats.
    """
    for k in range(u.shape[0]):
        i = int(np.floor((u[k] + t - lo) * inv_h))
        out[k] = i * scale if 0 <= i < n_cells else -1


@numba.njit(cache=True)
def rigid_search_rotated(px, py, base, angles, shifts, values, x0, y0, inv_h):
    """``fields.rigid_search``, the same result, with each point's cell found once per rotation and shift coordinate.

    For a rotation, a point's column depends only on the shift's x and its row only on the
    shift's y, so both are found once per distinct shift coordinate (not once per shift), with
    ``_sum_values``'s arithmetic; each shift's sum then adds the same cells' values in the same
    point order (the same float), and shifts are compared in their order under the same strict
    ``>``.
    """
    c0, s0 = np.cos(base[0]), np.sin(base[0])
    n = px.shape[0]
    qx = np.empty(n)
    qy = np.empty(n)
    for k in range(n):
        qx[k] = c0 * px[k] - s0 * py[k] + base[1]
        qy[k] = s0 * px[k] + c0 * py[k] + base[2]
    cx, cy = qx.mean(), qy.mean()
    ny, nx = values.shape
    flat = values.ravel()
    xs, x_of = _distinct(shifts[:, 0])
    ys, y_of = _distinct(shifts[:, 1])
    cols = np.empty((xs.shape[0], n), dtype=np.int64)
    rows = np.empty((ys.shape[0], n), dtype=np.int64)
    sums = np.empty((ys.shape[0], xs.shape[0]))
    best = -np.inf
    ba, btx, bty = base[0], base[1], base[2]
    ux = np.empty(n)
    uy = np.empty(n)
    for a in angles:
        c, s = np.cos(a), np.sin(a)
        for k in range(n):
            ux[k] = c * qx[k] - s * qy[k]
            uy[k] = s * qx[k] + c * qy[k]
        rx, ry = cx - (c * cx - s * cy), cy - (s * cx + c * cy)
        for q in range(xs.shape[0]):
            _cells(ux, rx + xs[q], x0, inv_h, nx, 1, cols[q])
        for q in range(ys.shape[0]):
            _cells(uy, ry + ys[q], y0, inv_h, ny, nx, rows[q])
        n_x = xs.shape[0]
        for b in range(ys.shape[0]):
            row = rows[b]
            for q in range(0, n_x, 2):  # two shifts per pass: two independent sums, each in point order
                col0, col1 = cols[q], cols[min(q + 1, n_x - 1)]
                t0 = t1 = 0.0
                for k in range(n):
                    r = row[k]
                    if r >= 0:
                        if col0[k] >= 0:
                            t0 += flat[r + col0[k]]
                        if col1[k] >= 0:
                            t1 += flat[r + col1[k]]
                sums[b, q] = t0
                if q + 1 < n_x:
                    sums[b, q + 1] = t1
        for m in range(shifts.shape[0]):
            sc = sums[y_of[m], x_of[m]]
            if sc > best:
                best = sc
                ba = base[0] + a
                btx = c * base[1] - s * base[2] + rx + shifts[m, 0]
                bty = s * base[1] + c * base[2] + ry + shifts[m, 1]
    return np.array([ba, btx, bty]), best


@numba.njit(cache=True)
def _placed(x, y, starts, transforms):
    """Every point moved by its leg's transform (``legs.apply_transforms``, same arithmetic)."""
    n = x.shape[0]
    ox = np.empty(n)
    oy = np.empty(n)
    for leg in range(starts.shape[0] - 1):
        c, s = np.cos(transforms[leg, 0]), np.sin(transforms[leg, 0])
        tx, ty = transforms[leg, 1], transforms[leg, 2]
        for k in range(starts[leg], starts[leg + 1]):
            ox[k] = c * x[k] - s * y[k] + tx
            oy[k] = s * x[k] + c * y[k] + ty
    return ox, oy


@numba.njit(cache=True)
def place_rooms(cands, rooms, values, offsets, shapes, geometry, rx, ry, tx_, ty_, tstarts, pivots, fx, fy, fstarts,
                stages, leg_correction, deltas, prior, window):
    """Best placement of one run in each of ``rooms`` and its score (module docstring).

    Parameters
    ----------
    cands : ndarray of shape (n_visited, k, 4)
        Global candidates ``(angle, tx, ty, coarse score)`` of each visited room.
    rooms : ndarray of shape (n_visited,), int64
        Index of each visited room in the packed fields.
    values, offsets, shapes, geometry
        :class:`PackedFields`.
    rx, ry : ndarray
        Points of the rigid refinement.
    tx_, ty_, tstarts, pivots : ndarray
        The thinned legs (points, leg starts, pivots) of the chain search.
    fx, fy, fstarts : ndarray
        All of the run's points and leg starts, the points scored.
    stages : tuple of (angles, shifts) pairs
        The rigid refinement's stages, in order (:func:`~gslbench.methods.drift.fields.rigid_search`).
    leg_correction : bool
    deltas, prior, window
        As :func:`~gslbench.methods.drift.fields.chain_search`.

    Returns
    -------
    scores : ndarray of shape (n_visited,)
        Field score of the best placement minus its turn penalty (-inf for an empty run).
    transforms : ndarray of shape (n_visited, n_legs, 3)
        The best placement's transform of every leg.
    """
    n_visited, k = cands.shape[0], cands.shape[1]
    n_legs = pivots.shape[0]
    scores = np.full(n_visited, -np.inf)
    best_t = np.zeros((n_visited, n_legs, 3))
    n_full, n_thin = fx.shape[0], max(tx_.shape[0], 1)
    for v in range(n_visited):
        r = rooms[v]
        ny, nx = shapes[r, 0], shapes[r, 1]
        field = values[offsets[r]:offsets[r] + ny * nx].reshape((ny, nx))
        x0, y0, inv_h = geometry[r, 0], geometry[r, 1], geometry[r, 2]
        for j in range(k):
            repeat = False
            for i in range(j):
                if cands[v, i, 0] == cands[v, j, 0] and cands[v, i, 1] == cands[v, j, 1] and cands[v, i, 2] == cands[v, j, 2]:
                    repeat = True
            if repeat:
                continue
            base = cands[v, j, :3].copy()
            for angles, shifts in stages:
                base, _ = rigid_search_rotated(rx, ry, base, angles, shifts, field, x0, y0, inv_h)
            if leg_correction:
                transforms = chain_search(tx_, ty_, tstarts, pivots, base, deltas, prior, window, field, x0, y0, inv_h)
                squares = np.zeros(n_legs)  # np.diff(angles, prepend=angles[0]) ** 2
                for leg in range(1, n_legs):
                    turn = transforms[leg, 0] - transforms[leg - 1, 0]
                    squares[leg] = turn * turn
                penalty = prior * numpy_sum(squares) * n_full / n_thin
            else:
                transforms = np.empty((n_legs, 3))
                for leg in range(n_legs):
                    transforms[leg] = base
                penalty = 0.0
            ox, oy = _placed(fx, fy, fstarts, transforms)
            score = _sum_values(ox, oy, 0.0, 0.0, 0.0, field, x0, y0, inv_h) - penalty
            if score > scores[v]:
                scores[v] = score
                best_t[v] = transforms
    return scores, best_t
