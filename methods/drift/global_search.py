"""Global placement of a cloud in every room's map: rotations x all translations, by FFT.

For each candidate rotation about the cloud's centroid, the rotated cloud is binned on a coarse
lattice and cross-correlated with every room's coarse field at once (FFT): the correlation at a
lag is the cloud's field score for that translation. The best lags of each room give the
candidate placements that :mod:`gslbench.methods.drift.classifier` then refines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy import fft as sp_fft

from gslbench.methods.drift.fields import Field


@dataclass(frozen=True)
class CoarseBank:
    """Coarse fields of every room, zero-padded to one square lattice, as FFT spectra.

    Attributes
    ----------
    spectra : ndarray of shape (n_rooms, size, size // 2 + 1), complex
        ``rfft2`` of each padded field.
    origins : ndarray of shape (n_rooms, 2)
        South-west corner of each field, metres.
    cell : float
        Lattice spacing, metres.
    size : int
        Side of the padded lattice, cells.
    radius : float
        Half-side of the square around the cloud's centroid that is binned, metres.
    """

    spectra: np.ndarray
    origins: np.ndarray
    cell: float
    size: int
    radius: float

    @classmethod
    def from_fields(cls, fields: list[Field], radius: float) -> "CoarseBank":
        """Pad fields (same cell) so that no lag wraps a cloud of half-side ``radius`` onto a field."""
        cell = fields[0].cell
        cloud_cells = int(np.ceil(2 * radius / cell))
        extent = max(max(f.values.shape) for f in fields)
        size = sp_fft.next_fast_len(extent + cloud_cells, real=True)
        padded = np.zeros((len(fields), size, size))
        for r, f in enumerate(fields):
            ny, nx = f.values.shape
            padded[r, :ny, :nx] = f.values
        origins = np.array([[f.x0, f.y0] for f in fields])
        return cls(sp_fft.rfft2(padded.astype(np.float32), workers=1), origins, cell, size, radius)

    def subset(self, rooms: np.ndarray) -> "CoarseBank":
        """The bank of the given rooms only, in that order (same lattice: each room's scores unchanged)."""
        return CoarseBank(self.spectra[rooms], self.origins[rooms], self.cell, self.size, self.radius)


def global_candidates(points: np.ndarray, bank: CoarseBank, angles: np.ndarray, top_k: int) -> np.ndarray:
    """The best placements of a cloud in every room of ``bank``.

    Parameters
    ----------
    points : ndarray of shape (n, 2)
        The cloud (dead-reckoning frame).
    bank : CoarseBank
    angles : ndarray of shape (n_angles,)
        Candidate rotations, radians.
    top_k : int
        Placements kept per room: the best lag of the ``top_k`` best angles that are local
        maxima over the (circular) list of angles.

    Returns
    -------
    ndarray of shape (n_rooms, top_k, 4)
        ``(angle, tx, ty, coarse score)``; a point p goes to ``R(angle) p + (tx, ty)`` in the
        room's frame. Rooms with fewer local maxima repeat their best.
    """
    n_rooms, size, cell = len(bank.spectra), bank.size, bank.cell
    centre = points.mean(axis=0)
    cloud_cells = int(np.ceil(2 * bank.radius / cell))
    rasters = np.zeros((len(angles), size * size), dtype=np.float32)
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    dx, dy = points[:, 0] - centre[0], points[:, 1] - centre[1]
    qx, qy = c * dx - s * dy, s * dx + c * dy
    ix = np.floor((qx + bank.radius) / cell).astype(np.int64)
    iy = np.floor((qy + bank.radius) / cell).astype(np.int64)
    inside = (ix >= 0) & (ix < cloud_cells) & (iy >= 0) & (iy < cloud_cells)
    rows = np.broadcast_to(np.arange(len(angles))[:, None], ix.shape)
    np.add.at(rasters, (rows[inside], iy[inside] * size + ix[inside]), 1.0)
    spectra = sp_fft.rfft2(rasters.reshape(len(angles), size, size), workers=1)
    corr = sp_fft.irfft2(np.conj(spectra)[None] * bank.spectra[:, None], s=(size, size), workers=1)
    flat = corr.reshape(n_rooms, len(angles), -1)
    best_lag = flat.argmax(axis=2)
    best = np.take_along_axis(flat, best_lag[..., None], axis=2)[..., 0]
    out = np.empty((n_rooms, top_k, 4))
    for r in range(n_rooms):
        peaks = np.flatnonzero((best[r] >= np.roll(best[r], 1)) & (best[r] >= np.roll(best[r], -1)))
        order = peaks[np.argsort(-best[r, peaks], kind="stable")][:top_k]
        order = np.concatenate([order, np.repeat(order[:1], top_k - len(order))])
        for k, a in enumerate(order):
            ky, kx = divmod(int(best_lag[r, a]), size)
            lag = np.array([kx - size if kx >= size - cloud_cells else kx, ky - size if ky >= size - cloud_cells else ky])
            ca, sa = np.cos(angles[a]), np.sin(angles[a])
            rc = np.array([ca * centre[0] - sa * centre[1], sa * centre[0] + ca * centre[1]])
            t = bank.origins[r] + bank.radius + lag * cell - rc
            out[r, k] = angles[a], t[0], t[1], best[r, a]
    return out


#: block sides of the branch-and-bound pyramid: 1, 2, 4, ..., 2 ** (PYRAMID_LEVELS - 1) lags
PYRAMID_LEVELS = 5


@dataclass(frozen=True)
class CoarsePyramids:
    """Every room's coarse field as max-pooled pyramids, for the branch-and-bound global search.

    Level ``l`` of a room holds, at each cell, the largest field value of the ``2**l`` x ``2**l``
    block of cells from it (level 0: the field itself, rounded to float32 as the FFT bank's, then
    held as float64, which the bounds read faster and which changes no value), on the field
    padded with ``cloud_cells`` zero cells on every side, so that the score bound of a block of
    lags is one lookup per occupied cloud cell (Olson, "Real-time correlative scan matching",
    ICRA 2009).

    Attributes
    ----------
    values : ndarray of shape (total,), float64
        Every room's levels, row-major, one room after the other.
    offsets : ndarray of shape (n_rooms,), int64
    shapes : ndarray of shape (n_rooms, 4), int64
        ``(ny, nx, H, W)``: the field's cells and the padded lattice's.
    cloud_cells : int
    """

    values: np.ndarray
    offsets: np.ndarray
    shapes: np.ndarray
    cloud_cells: int
    levels: int

    @classmethod
    def from_fields(cls, fields: list[Field], radius: float, levels: int = PYRAMID_LEVELS) -> "CoarsePyramids":
        """The pyramids of fields of one cell for clouds of half-side ``radius`` (as :class:`CoarseBank`)."""
        cc = int(np.ceil(2 * radius / fields[0].cell))
        parts, shapes = [], []
        for f in fields:
            ny, nx = f.values.shape
            level = np.zeros((ny + 2 * cc, nx + 2 * cc), dtype=np.float32)
            level[cc:cc + ny, cc:cc + nx] = f.values.astype(np.float32)
            stack = [level]
            for lev in range(1, levels):
                d = 1 << (lev - 1)
                m = stack[-1].copy()
                m[:, :-d] = np.maximum(m[:, :-d], m[:, d:])
                m[:-d, :] = np.maximum(m[:-d, :], m[d:, :])
                stack.append(m)
            parts.append(np.stack(stack).ravel())
            shapes.append((ny, nx, ny + 2 * cc, nx + 2 * cc))
        sizes = np.array([len(p) for p in parts], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        # zeros past the end: the children of a block at the lattice's edge are read before the ones
        # past the lags are dropped (``_best_lag``), up to half a top block further
        tail = np.zeros((1 << levels) * (max(s[3] for s in shapes) + 1), dtype=np.float32)
        return cls(np.concatenate(parts + [tail]).astype(np.float64), offsets, np.array(shapes, dtype=np.int64).reshape(-1, 4), cc, levels)


def cloud_cells(points: np.ndarray, radius: float, cell: float, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The occupied cells of the rotated, binned cloud of every angle (the FFT raster's non-zero cells).

    Returns
    -------
    cells : ndarray of shape (n_angles, n_points, 2), int64
        ``(iy, ix)`` of each angle's distinct occupied cells, in raster order, first ``counts`` rows.
    weights : ndarray of shape (n_angles, n_points), float64
        The points in each cell.
    counts : ndarray of shape (n_angles,), int64
        Distinct occupied cells per angle.
    """
    cc = int(np.ceil(2 * radius / cell))
    centre = points.mean(axis=0)
    key = np.empty((len(angles), len(points)), dtype=np.int64)
    _cell_keys(np.ascontiguousarray(points[:, 0], dtype=np.float64), np.ascontiguousarray(points[:, 1], dtype=np.float64),
               float(centre[0]), float(centre[1]), np.cos(angles), np.sin(angles), float(radius), float(cell), cc, key)
    key.sort(axis=1)
    cells = np.zeros((key.shape[0], key.shape[1], 2), dtype=np.int64)
    weights = np.zeros(key.shape)
    counts = np.zeros(key.shape[0], dtype=np.int64)
    _runs(key, cc, cells, weights, counts)
    return cells, weights, counts


@numba.njit(cache=True)
def _cell_keys(px, py, cx, cy, cos, sin, radius, cell, cc, key):
    """``key[a, k]``: point k's cell ``iy * cc + ix`` under angle a (``cc * cc`` outside the square).

    The point ``(c dx - s dy, s dx + c dy)`` (``dx = x - cx``, ...) is binned at
    ``floor((q + radius) / cell)``: numpy's elementwise arithmetic, the same floats (the
    cosines and sines come from numpy).
    """
    for a in range(key.shape[0]):
        c, s = cos[a], sin[a]
        for k in range(px.shape[0]):
            dx, dy = px[k] - cx, py[k] - cy
            ix = int(np.floor((c * dx - s * dy + radius) / cell))
            iy = int(np.floor((s * dx + c * dy + radius) / cell))
            key[a, k] = iy * cc + ix if 0 <= ix < cc and 0 <= iy < cc else cc * cc


@numba.njit(cache=True)
def _runs(key, cc, cells, weights, counts):
    """Per row of sorted cell keys (``iy * cc + ix``; ``cc * cc``: outside): the distinct cells, their point counts, how many."""
    for a in range(key.shape[0]):
        m = 0
        for k in range(key.shape[1]):
            v = key[a, k]
            if v >= cc * cc:
                break
            if k > 0 and v == key[a, k - 1]:
                weights[a, m - 1] += 1.0
                continue
            cells[a, m, 0], cells[a, m, 1] = v // cc, v % cc
            weights[a, m] = 1.0
            m += 1
        counts[a] = m


@numba.njit(cache=True, inline="always")
def _sums4(values, flat, weights, n, s0, s1, s2, s3, out):
    """Sums over the cloud's cells (``flat``: ``iy * W + ix``) of weight x ``values[start + flat]``, for four starts at once.

    Each sum is float64 in cell order, so that it is the same float whichever other starts it
    shares the pass with (the four independent sums only overlap in time).
    """
    t0 = t1 = t2 = t3 = 0.0
    for c in range(n):
        w, f = weights[c], flat[c]
        t0 += w * values[s0 + f]
        t1 += w * values[s1 + f]
        t2 += w * values[s2 + f]
        t3 += w * values[s3 + f]
    out[0], out[1], out[2], out[3] = t0, t1, t2, t3


@numba.njit(cache=True)
def _workspace(n_top, levels):
    """Work arrays of :func:`_best_lag` for a room of ``n_top`` top-level blocks, allocated once per room.

    ``(stack, istack, tb, order, four, cb, starts, wys, wxs, cy, cx, corder)``: the search stack
    (bounds; level, lag y, lag x), the top level's bounds and their order, and small buffers.
    """
    rows = n_top + 16 * levels
    f4 = np.empty((2, 4))
    i4 = np.empty((6, 4), dtype=np.int64)
    return (np.empty(rows), np.empty((rows, 3), dtype=np.int64), np.empty(n_top), np.empty(n_top, dtype=np.int64),
            f4[0], f4[1], i4[0], i4[1], i4[2], i4[3], i4[4], i4[5])


@numba.njit(cache=True, inline="always")
def _ascending(b, n, order):
    """``order[:n]``: the indices of ``b[:n]`` in ascending order (insertion sort, no allocation; n is small)."""
    for i in range(n):
        j = i
        while j > 0 and b[order[j - 1]] > b[i]:
            order[j] = order[j - 1]
            j -= 1
        order[j] = i


@numba.njit(cache=True)
def _best_lag(values, offset, ny, nx, H, W, flat, weights, n, cc, size, init_y, init_x, levels, work):
    """The lag of largest correlation over ``[-cc, ny - 1] x [-cc, nx - 1]``, exact, by branch and bound.

    Depth first from the top level's blocks, children in descending bound order; a block whose
    bound is below the best exact score so far is dropped (bounds are sums of larger terms in
    the same order, so never below the exact score). Starts from the exact scores around
    ``(init_y, init_x)``; ties go to the FFT's order (``lag mod size``, row-major). The blocks
    holding the best lag are never dropped, so neither the start nor the order of search
    changes the result. ``work``: :func:`_workspace` of this room.
    """
    stack, istack, tb, order, four, cb, starts, wys, wxs, cy, cx, corder = work
    top = levels - 1
    side = 1 << top
    plane = H * W
    nbx = (nx + cc + side - 1) // side
    n_top = tb.shape[0]
    base = offset + top * plane
    for k0 in range(0, n_top, 4):  # the top level's bounds, four blocks per pass over the cells
        for q in range(4):
            by, bx = divmod(min(k0 + q, n_top - 1), nbx)
            starts[q] = base + by * side * W + bx * side  # block (-cc + by side, -cc + bx side), padded by cc
        _sums4(values, flat, weights, n, starts[0], starts[1], starts[2], starts[3], four)
        for q in range(min(4, n_top - k0)):
            tb[k0 + q] = four[q]
    _ascending(tb, n_top, order)
    m = 0
    for i in order:
        by, bx = divmod(i, nbx)
        stack[m] = tb[i]
        istack[m, 0], istack[m, 1], istack[m, 2] = top, -cc + by * side, -cc + bx * side
        m += 1
    best, bkey, bly, blx = -np.inf, 0, init_y, init_x
    y_lo, y_hi = max(init_y - 1, -cc), min(init_y + 1, ny - 1)
    x_lo, x_hi = max(init_x - 1, -cc), min(init_x + 1, nx - 1)
    n_warm = min(8, (y_hi - y_lo + 1) * (x_hi - x_lo + 1))  # the 3 x 3 lags but the last: two passes of four
    for k0 in range(0, n_warm, 4):  # warm start: the exact scores of the lags around the hint, four per pass
        for q in range(4):
            k = min(k0 + q, n_warm - 1)
            dy, dx = divmod(k, x_hi - x_lo + 1)
            wys[q], wxs[q] = y_lo + dy, x_lo + dx
            starts[q] = offset + (wys[q] + cc) * W + wxs[q] + cc
        _sums4(values, flat, weights, n, starts[0], starts[1], starts[2], starts[3], four)
        for q in range(min(4, n_warm - k0)):
            b, wy, wx = four[q], wys[q], wxs[q]
            key = (wy % size) * size + (wx % size)
            if b > best or (b == best and key < bkey):
                best, bkey, bly, blx = b, key, wy, wx
    while m > 0:
        m -= 1
        b, lev, ly, lx = stack[m], istack[m, 0], istack[m, 1], istack[m, 2]
        if b < best:
            continue
        if lev == 0:
            key = (ly % size) * size + (lx % size)
            if b > best or (b == best and key < bkey):
                best, bkey, bly, blx = b, key, ly, lx
            continue
        half = 1 << (lev - 1)
        s0 = offset + (lev - 1) * plane + (ly + cc) * W + lx + cc
        _sums4(values, flat, weights, n, s0, s0 + half, s0 + half * W, s0 + half * W + half, four)
        q = 0
        for dy in range(2):
            for dx in range(2):
                y2, x2 = ly + dy * half, lx + dx * half
                if y2 <= ny - 1 and x2 <= nx - 1:
                    cb[q] = four[2 * dy + dx]
                    cy[q], cx[q] = y2, x2
                    q += 1
        _ascending(cb, q, corder)
        for t in range(q):
            i = corder[t]
            if cb[i] >= best:
                stack[m] = cb[i]
                istack[m, 0], istack[m, 1], istack[m, 2] = lev - 1, cy[i], cx[i]
                m += 1
    return best, bly, blx


@numba.njit(cache=True)
def _best_lags(values, offsets, shapes, rooms, cells, weights, counts, cc, size, levels):
    """``_best_lag`` of every room of ``rooms`` and every angle: best (n, a), lag y and x (n, a), int."""
    n_rooms, n_angles = rooms.shape[0], cells.shape[0]
    best = np.empty((n_rooms, n_angles))
    lag_y = np.zeros((n_rooms, n_angles), dtype=np.int64)
    lag_x = np.zeros((n_rooms, n_angles), dtype=np.int64)
    side = 1 << (levels - 1)
    flat = np.empty(cells.shape[1], dtype=np.int64)
    for v in range(n_rooms):
        r = rooms[v]
        ny, nx, H, W = shapes[r, 0], shapes[r, 1], shapes[r, 2], shapes[r, 3]
        work = _workspace(((ny + cc + side - 1) // side) * ((nx + cc + side - 1) // side), levels)
        iy, ix = 0, 0
        for a in range(n_angles):
            for c in range(counts[a]):
                flat[c] = cells[a, c, 0] * W + cells[a, c, 1]
            b, iy, ix = _best_lag(values, offsets[r], ny, nx, H, W, flat, weights[a], counts[a], cc, size, iy, ix, levels,
                                  work)
            best[v, a], lag_y[v, a], lag_x[v, a] = b, iy, ix
    return best, lag_y, lag_x


def pyramid_candidates(points: np.ndarray, bank: CoarseBank, pyramids: CoarsePyramids, rooms: np.ndarray,
                       angles: np.ndarray, top_k: int) -> np.ndarray:
    """:func:`global_candidates` of ``rooms`` by branch and bound instead of the FFT (``docs/speed.md``).

    The best lag of each room and angle is found exactly (the FFT's float32 correlation finds it
    up to rounding: on near ties the two may pick different lags); the rest is as
    :func:`global_candidates`, with the exact best scores in place of the FFT's.

    Parameters
    ----------
    points, bank, angles, top_k
        As :func:`global_candidates` (``bank`` gives the origins, the cell and the radius).
    pyramids : CoarsePyramids
        The same rooms' pyramids.
    rooms : ndarray of shape (n_visited,), int64
        The rooms searched, indices into ``bank`` and ``pyramids``.
    """
    cells, weights, counts = cloud_cells(points, bank.radius, bank.cell, angles)
    cc = pyramids.cloud_cells
    best, lag_y, lag_x = _best_lags(pyramids.values, pyramids.offsets, pyramids.shapes, np.asarray(rooms, dtype=np.int64),
                                    cells, weights, counts, cc, bank.size, pyramids.levels)
    centre = points.mean(axis=0)
    peaks = (best >= np.roll(best, 1, axis=1)) & (best >= np.roll(best, -1, axis=1))
    order = np.argsort(np.where(peaks, -best, np.inf), axis=1, kind="stable")[:, :top_k]
    n_peaks = peaks.sum(axis=1)
    order = np.where(np.arange(top_k)[None] < np.minimum(n_peaks, top_k)[:, None], order, order[:, :1])
    ca, sa = np.cos(angles[order]), np.sin(angles[order])
    rcx, rcy = ca * centre[0] - sa * centre[1], sa * centre[0] + ca * centre[1]
    lx, ly = np.take_along_axis(lag_x, order, axis=1), np.take_along_axis(lag_y, order, axis=1)
    origins = bank.origins[np.asarray(rooms)]
    out = np.empty((len(rooms), top_k, 4))
    out[..., 0] = angles[order]
    out[..., 1] = origins[:, 0, None] + bank.radius + lx * bank.cell - rcx
    out[..., 2] = origins[:, 1, None] + bank.radius + ly * bank.cell - rcy
    out[..., 3] = np.take_along_axis(best, order, axis=1)
    return out
