"""Exact nearest-node distances, compiled: every node, or only the few a cell index allows.

Both kernels return, for each point, the distance to the nearest map node *bit for bit* as the
numpy reference :func:`gslbench.methods.kohonen.fine_shift.nearest_node_score` computes it: the same IEEE-754
operations in the same order (difference, square, sum of the two squares, minimum, square
root; no fast-math, hence no fused multiply-add), each correctly rounded. :class:`CellIndex`
only skips nodes that provably cannot be the nearest, which leaves the minimum unchanged (the
minimum of the same squared distances, however it is taken, is the same float).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numba
import numpy as np

#: Side of an index cell (metres): small cells keep the candidate lists short (2-3 nodes).
CELL_M = 0.1

#: Margin (metres) on the pruning test, far above float64 rounding of the distances involved.
_MARGIN_M = 1e-9


@numba.njit(cache=True)
def all_node_distances(xs: np.ndarray, ys: np.ndarray, nx: np.ndarray, ny: np.ndarray, out: np.ndarray) -> None:
    """``out[p]`` = distance from (xs[p], ys[p]) to the nearest of the nodes (nx, ny)."""
    n = xs.shape[0]
    for p in range(n):
        out[p] = np.inf
    for q in range(nx.shape[0]):  # nodes outer, points inner: the inner loop vectorises
        for p in range(n):
            dx = xs[p] - nx[q]
            dy = ys[p] - ny[q]
            d = dx * dx + dy * dy
            if d < out[p]:
                out[p] = d
    for p in range(n):
        out[p] = math.sqrt(out[p])


@numba.njit(cache=True)
def shifted_cell_sum(xs: np.ndarray, ys: np.ndarray, fi: np.ndarray, fj: np.ndarray, a: int, b: int, sx: float,
                     sy: float, bits: int, nx: np.ndarray, ny: np.ndarray, ncx: int, ncy: int, pairs: np.ndarray,
                     starts: np.ndarray, members: np.ndarray, slots: np.ndarray, dist: np.ndarray) -> float:
    """Sum, in sequence, of the distances from (xs[p] + sx, ys[p] + sy) to the nearest node (nx, ny); ``dist[slots[p]]`` gets each.

    Each distance is :func:`all_node_distances`' bit for bit. The translation is ``a, b``
    lattice steps (``sx, sy`` its value in metres) and ``fi[p], fj[p]`` is point p's lattice
    cell, ``floor((xs[p] - x0) / step)`` (likewise in y), so the moved point lies in index cell
    ``((fi[p] + a) >> bits, (fj[p] + b) >> bits)`` up to float64 rounding (about 1e-14 m),
    which :class:`CellIndex` covers; no division per point. ``ncx ... members`` are one room's
    :class:`CellIndex` fields (``pairs`` and ``starts`` that room's rows); points off the grid
    are compared with every node. Point p's distance is also written to ``dist[slots[p]]`` (its
    place in the cloud's own order, for numpy's mean of them).
    """
    total = 0.0
    for p in range(xs.shape[0]):
        x = xs[p] + sx  # the same additions as `points + shift` in numpy
        y = ys[p] + sy
        i = (fi[p] + a) >> bits
        j = (fj[p] + b) >> bits
        if 0 <= i < ncx and 0 <= j < ncy:
            c = i * ncy + j
            q0, q1 = pairs[c, 0], pairs[c, 1]
            if q0 >= 0:  # one or two candidates (most cells): no inner loop
                dx = x - nx[q0]
                dy = y - ny[q0]
                d0 = dx * dx + dy * dy
                dx = x - nx[q1]
                dy = y - ny[q1]
                d1 = dx * dx + dy * dy
                best = min(d0, d1)
            else:
                best = np.inf
                for m in range(starts[c], starts[c + 1]):
                    q = members[m]
                    dx = x - nx[q]
                    dy = y - ny[q]
                    best = min(best, dx * dx + dy * dy)
        else:  # off the index: every node
            best = np.inf
            for q in range(nx.shape[0]):
                dx = x - nx[q]
                dy = y - ny[q]
                best = min(best, dx * dx + dy * dy)
        d = math.sqrt(best)
        dist[slots[p]] = d
        total += d
    return total


@numba.njit(cache=True)
def _cell_lists(nx: np.ndarray, ny: np.ndarray, x0: float, y0: float, cell: float, ncx: int, ncy: int, reach: float,
                counts: np.ndarray, members: np.ndarray) -> None:
    """Nodes within D(c) + ``reach`` of each cell centre c: counted into ``counts`` if ``members``
    is empty, else written into ``members``, cell after cell (row-major), in node order."""
    fill = members.shape[0] > 0
    dist = np.empty(nx.shape[0])
    k = 0
    for i in range(ncx):
        cx = x0 + (i + 0.5) * cell
        for j in range(ncy):
            cy = y0 + (j + 0.5) * cell
            nearest = np.inf
            for q in range(nx.shape[0]):
                dist[q] = math.sqrt((cx - nx[q]) ** 2 + (cy - ny[q]) ** 2)
                nearest = min(nearest, dist[q])
            n_listed = 0
            for q in range(nx.shape[0]):
                if dist[q] <= nearest + reach:
                    if fill:
                        members[k] = q
                        k += 1
                    n_listed += 1
            counts[i * ncy + j] = n_listed


@dataclass(frozen=True)
class CellIndex:
    """Per room, the nodes that can be nearest to some point of each square cell of a grid.

    Each cell is taken 2e-9 m larger on every side than its square, so that a point assigned
    to it with float64 rounding (about 1e-14 m, see :func:`shifted_cell_sum`) is covered. For
    such an enlarged cell of centre c and half-diagonal r' (<= r + 3e-9 m, r the square's),
    every point x has D(x) <= D(c) + r' (D: distance to the nearest node), while a node j has
    |x - n_j| >= |c - n_j| - r'. So a node with |c - n_j| > D(c) + 2 r' cannot be the nearest
    to any point of the cell and is left out (listing up to D(c) + 2 r + 7e-9 m: 1e-9 m for
    rounding the distances): the minimum over the cell's list is the minimum over all nodes.

    Attributes
    ----------
    origin : ndarray of shape (2,)
        Corner of cell (0, 0), metres.
    cell_m : float
        Cell side, metres.
    shape : (int, int)
        Cells along x and y; points off the grid are compared with every node.
    starts : ndarray of shape (n_rooms, ncx * ncy + 1), int64
        Room r's cell c lists ``members[starts[r, c]:starts[r, c + 1]]``.
    members : ndarray of shape (n_entries,), int32
        Node indices (into that room's node array).
    pairs : ndarray of shape (n_rooms, ncx * ncy, 2), int32
        A cell's first and last listed node if it lists one or two (the same node twice if
        one), else (-1, -1): the common case without an inner loop.
    """

    origin: np.ndarray
    cell_m: float
    shape: tuple[int, int]
    starts: np.ndarray
    members: np.ndarray
    pairs: np.ndarray

    @classmethod
    def build(cls, nodes_per_room: Sequence[np.ndarray], origin: np.ndarray, size: tuple[float, float],
              cell_m: float = CELL_M) -> "CellIndex":
        """Index the box ``origin + [0, size[0]] x [0, size[1]]`` for each room's nodes."""
        ncx, ncy = (max(1, int(math.ceil(s / cell_m))) for s in size)
        reach = 2 * (cell_m * math.sqrt(2) / 2 + 3 * _MARGIN_M) + _MARGIN_M  # cells enlarged by 2e-9 m a side
        starts = np.empty((len(nodes_per_room), ncx * ncy + 1), dtype=np.int64)
        members, offset = [], 0
        for r, nodes in enumerate(nodes_per_room):
            nx, ny = (np.ascontiguousarray(nodes[:, k], dtype=np.float64) for k in (0, 1))
            counts = np.empty(ncx * ncy, dtype=np.int64)
            _cell_lists(nx, ny, origin[0], origin[1], cell_m, ncx, ncy, reach, counts, np.empty(0, dtype=np.int32))
            starts[r, 0] = offset
            starts[r, 1:] = offset + np.cumsum(counts)
            listed = np.empty(int(counts.sum()), dtype=np.int32)
            _cell_lists(nx, ny, origin[0], origin[1], cell_m, ncx, ncy, reach, counts, listed)
            members.append(listed)
            offset += len(listed)
        members = np.concatenate(members)
        counts = np.diff(starts, axis=1)
        first, last = members[starts[:, :-1]], members[starts[:, 1:] - 1]  # every list holds >= 1 node
        pairs = np.where((counts <= 2)[..., None], np.stack([first, last], axis=-1), -1).astype(np.int32)
        return cls(origin=np.asarray(origin, dtype=np.float64), cell_m=float(cell_m), shape=(ncx, ncy),
                   starts=starts, members=members, pairs=pairs)

    @property
    def mean_candidates(self) -> float:
        """Mean nodes listed per cell (all rooms)."""
        return len(self.members) / (self.starts.shape[0] * (self.starts.shape[1] - 1))


def compiled_score(points: np.ndarray, nodes: np.ndarray) -> float:
    """:func:`gslbench.methods.kohonen.fine_shift.nearest_node_score`, bit for bit, from compiled per-point distances.

    The distances are numpy's exactly (module docstring) and their mean is numpy's own
    ``mean``, so the result is identical; it is several times faster for thousands of points.
    """
    dist = np.empty(len(points))
    all_node_distances(np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]),
                       np.ascontiguousarray(nodes[:, 0]), np.ascontiguousarray(nodes[:, 1]), dist)
    return float(dist.mean())
