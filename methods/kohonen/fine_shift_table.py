"""Lookup tables of the fine-shift search: distance to the nearest map node, sampled on a lattice.

:class:`DistanceTable` gives, for one cloud, an approximate score of every room and every
candidate translation at once (sums of table look-ups), with a proven bound on the error, so
that :func:`gslbench.methods.kohonen.fine_shift.fine_shift_search` can discard most candidates without scoring
them and still return exactly the brute force's choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numba
import numpy as np

from gslbench.methods.kohonen.nearest_node import CELL_M, CellIndex

#: Largest lattice spacing (metres). Finer cells tighten the error bound (fewer candidates scored
#: in full) at the cost of memory and build time; 2 cm (3 cells per 5 cm step) keeps both small.
MAX_CELL_M = 0.02

#: Absolute slack on the error bound for float64 rounding of lattice positions (about 1e-14 m).
_ROUNDING_SLACK_M = 1e-9


@numba.njit(cache=True)
def _distance_grid(nx: np.ndarray, ny: np.ndarray, x0: float, y0: float, step: float, out: np.ndarray) -> None:
    """``out[i, j]`` = distance from (x0 + i step, y0 + j step) to the nearest node (nx, ny)."""
    gx, gy = out.shape
    ys = y0 + np.arange(gy) * step
    best = np.empty(gy)
    for i in range(gx):
        x = x0 + i * step
        best[:] = np.inf
        for q in range(nx.shape[0]):  # nodes outer, cells inner: the inner loop vectorises
            dx = x - nx[q]
            d2x = dx * dx
            for j in range(gy):
                dy = ys[j] - ny[q]
                d = d2x + dy * dy
                if d < best[j]:
                    best[j] = d
        for j in range(gy):
            out[i, j] = math.sqrt(best[j])


@numba.njit(cache=True)
def _accumulate(rows: np.ndarray, n_rooms: int, rho: np.ndarray, sigma: np.ndarray, ci: np.ndarray, cj: np.ndarray,
                block_starts: np.ndarray, n_steps: int, out: np.ndarray) -> None:
    """``out[k, a, b * n_rooms + room] += values[rho, sigma, ci + a - n, cj + b - n, room]`` over block k's points.

    ``rows`` is the table viewed as (sub, sub, GX, GY * n_rooms): with rooms the last axis, one
    point's look-ups for a row of translations and every room are one contiguous run, added by
    an explicit loop over views (it vectorises; an array-expression ``+=`` on slices is about 3x
    slower here); the integer sums are exact. Block k is points ``block_starts[k]`` to
    ``block_starts[k + 1] - 1``.
    """
    width = 2 * n_steps + 1
    run = width * n_rooms
    for k in range(block_starts.shape[0] - 1):
        acc = out[k]
        for p in range(block_starts[k], block_starts[k + 1]):
            start = (cj[p] - n_steps) * n_rooms
            i0 = ci[p] - n_steps
            plane = rows[rho[p], sigma[p]]
            for a in range(width):
                src = plane[i0 + a, start : start + run]
                dst = acc[a]
                for q in range(run):
                    dst[q] += src[q]


class BlockSums(NamedTuple):
    """Table look-ups of one cloud summed block by block (:meth:`DistanceTable.block_sums`).

    Attributes
    ----------
    order : ndarray of shape (n_points,), int64
        The points in anchor order; block k is ``order[block_starts[k]:block_starts[k + 1]]``.
    block_starts : ndarray of shape (n_blocks + 1,), int64
    sums : ndarray of shape (n_blocks, n_rooms, (2 n_steps + 1) ** 2), int32 or int64
        Block k's look-ups summed, in table units (exact integers), per room and candidate
        translation (:func:`gslbench.methods.kohonen.fine_shift.candidate_shifts` order).
    slack : ndarray of shape (n_blocks,)
        For every room and translation t, block k's exact sum of distances lies within
        ``slack[k]`` metres of ``sums[k] * quantum`` (see :meth:`DistanceTable.anchors`).
    """

    order: np.ndarray
    block_starts: np.ndarray
    sums: np.ndarray
    slack: np.ndarray


@dataclass(frozen=True)
class DistanceTable:
    """Distance to the nearest node of each room's map, sampled on one shared lattice.

    The lattice has spacing ``h = step / sub``, so every candidate translation is a whole
    number of lattice cells. It is stored as ``sub x sub`` interleaved coarse grids of spacing
    ``step``: lattice point ``(I sub + rho, J sub + sigma)``, at
    ``origin + (rho h + I step, sigma h + J step)``, is ``values[rho, sigma, I, J, room]``,
    in units of ``quantum`` metres. Anchors (the lattice points a cloud's points snap to) keep
    ``n_steps`` coarse cells from every edge, so every translation of an anchor stays on the table.

    Attributes
    ----------
    values : ndarray of shape (sub, sub, GX, GY, n_rooms), uint16
        Distances, rounded to whole quanta (error at most ``quantum / 2``).
    quantum : float
        Metres per table unit, a power of two (2**-11 m, about 0.5 mm, unless distances exceed 32 m).
    origin : ndarray of shape (2,)
        Position of lattice point (0, 0), metres.
    step : float
        Translation step, metres.
    sub : int
        Lattice cells per translation step.
    n_steps : int
        Translations run from ``-n_steps`` to ``n_steps`` steps per axis.
    cells : gslbench.methods.kohonen.nearest_node.CellIndex
        Over the same box: the exact nearest-node search used to score candidates in full. Its
        cells are ``2 ** cell_bits`` translation steps wide, aligned with the lattice, so that a
        point's cell after a translation is its cell before, offset by whole steps
        (:func:`gslbench.methods.kohonen.nearest_node.shifted_cell_sum`).
    cell_bits : int
        See ``cells``: the largest power of two steps not wider than ``CELL_M`` (at least 1 step).
    """

    values: np.ndarray
    quantum: float
    origin: np.ndarray
    step: float
    sub: int
    n_steps: int
    cells: CellIndex
    cell_bits: int

    @classmethod
    def build(
        cls,
        nodes_per_room: Sequence[np.ndarray],
        n_steps: int,
        shift_step_m: float,
        extent: tuple[float, float],
    ) -> "DistanceTable":
        """Tables whose anchors cover ``[0, extent[0]] x [0, extent[1]]``.

        Points beyond that box snap to the nearest edge anchor: results stay exact, only the
        bound gets looser (more candidates scored in full).

        Parameters
        ----------
        nodes_per_room : sequence of ndarray of shape (n_nodes_r, 2)
            Each room's (surviving) map nodes, metres.
        n_steps : int
            Translations run from ``-n_steps`` to ``n_steps`` steps per axis.
        shift_step_m : float
            Translation step, metres.
        extent : (float, float)
            Width and height the anchors cover, normally the training clouds' extent.
        """
        sub = max(1, math.ceil(shift_step_m / MAX_CELL_M - 1e-9))
        h = shift_step_m / sub
        gx = int(math.ceil(extent[0] / shift_step_m)) + 2 + 2 * n_steps
        gy = int(math.ceil(extent[1] / shift_step_m)) + 2 + 2 * n_steps
        origin = np.array([-n_steps * shift_step_m, -n_steps * shift_step_m])
        far = origin + np.array([gx, gy]) * shift_step_m
        corners = np.array([origin, [origin[0], far[1]], [far[0], origin[1]], far])
        # D(x) <= |x - n0| for any node n0, and |x - n0| is largest at a corner of the box
        largest = max(float(np.hypot(*(corners - nodes[0]).T).max()) for nodes in nodes_per_room)
        quantum = 2.0**-11
        while largest / quantum >= np.iinfo(np.uint16).max:
            quantum *= 2.0
        values = np.empty((sub, sub, gx, gy, len(nodes_per_room)), dtype=np.uint16)
        grid = np.empty((gx, gy))
        for r, nodes in enumerate(nodes_per_room):
            nx, ny = (np.ascontiguousarray(nodes[:, k], dtype=np.float64) for k in (0, 1))
            for rho in range(sub):
                for sigma in range(sub):
                    _distance_grid(nx, ny, origin[0] + rho * h, origin[1] + sigma * h, shift_step_m, grid)
                    values[rho, sigma, :, :, r] = np.rint(grid / quantum)
        cell_bits = max(0, math.floor(math.log2(CELL_M / shift_step_m) + 1e-9))
        cells = CellIndex.build(nodes_per_room, origin, (gx * shift_step_m, gy * shift_step_m), shift_step_m * 2**cell_bits)
        return cls(values=values, quantum=quantum, origin=origin, step=shift_step_m, sub=sub, n_steps=n_steps,
                   cells=cells, cell_bits=cell_bits)

    def anchors(self, points: np.ndarray) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        """Snap points to anchor lattice points and bound each point's look-up error.

        For a point p with anchor g and a candidate translation t (a whole number of cells),
        the table holds D(g + t) to within ``quantum / 2``, D being the distance to the nearest
        node. D is 1-Lipschitz, so |D(p + t) - D(g + t)| <= |p - g| =: e_p, and the look-up
        differs from D(p + t) by at most e_p + quantum / 2 (+ 1e-9 m for float64 rounding),
        for every candidate translation at once.

        Returns
        -------
        index : tuple of 4 ndarray of shape (n_points,), int64
            ``rho, sigma, I, J`` of each anchor (see the class docstring).
        slack : ndarray of shape (n_points,)
            |look-up - D(p + t)| <= slack[p] (metres) for every candidate translation t.
        """
        h = self.step / self.sub
        gx, gy = self.values.shape[2:4]
        lo = self.n_steps * self.sub
        fine_i = np.clip(np.rint((points[:, 0] - self.origin[0]) / h), lo, (gx - self.n_steps) * self.sub - 1)
        fine_j = np.clip(np.rint((points[:, 1] - self.origin[1]) / h), lo, (gy - self.n_steps) * self.sub - 1)
        ci, rho = np.divmod(fine_i.astype(np.int64), self.sub)
        cj, sigma = np.divmod(fine_j.astype(np.int64), self.sub)
        ax = self.origin[0] + rho * h + ci * self.step
        ay = self.origin[1] + sigma * h + cj * self.step
        e = np.hypot(points[:, 0] - ax, points[:, 1] - ay)
        return (rho, sigma, ci, cj), e + (self.quantum / 2 + _ROUNDING_SLACK_M)

    def block_sums(self, points: np.ndarray, n_blocks: int) -> BlockSums:
        """Look-ups of every room and candidate translation, summed over blocks of points.

        The points are sorted by anchor (neighbouring look-ups: cache-friendly) and cut into
        ``n_blocks`` runs of near-equal length (fewer if there are fewer points); each run's
        look-ups are summed separately, in one compiled pass for all blocks, rooms and
        translations.

        Parameters
        ----------
        points : ndarray of shape (n_points, 2), n_points >= 1
        n_blocks : int, >= 1
        """
        (rho, sigma, ci, cj), slack = self.anchors(points)
        gx, gy = self.values.shape[2:4]
        order = np.argsort(((rho * self.sub + sigma) * gx + ci) * gy + cj, kind="stable")  # table order
        n_blocks = max(1, min(n_blocks, len(points)))
        block_starts = np.linspace(0, len(points), n_blocks + 1).round().astype(np.int64)
        width = 2 * self.n_steps + 1
        n_rooms = self.values.shape[4]
        # int32 sums are exact while n_points * 65535 < 2**31 (and vectorise twice as wide)
        acc = np.zeros((n_blocks, width, width * n_rooms), dtype=np.int32 if len(points) < 2**15 else np.int64)
        rows = self.values.reshape(*self.values.shape[:3], -1)
        _accumulate(rows, n_rooms, rho[order], sigma[order], ci[order], cj[order], block_starts, self.n_steps, acc)
        sums = acc.reshape(n_blocks, width * width, n_rooms).transpose(0, 2, 1)
        slack = np.add.reduceat(slack[order], block_starts[:-1])
        return BlockSums(order=order, block_starts=block_starts, sums=sums, slack=slack)

    def approximate_scores(self, points: np.ndarray) -> tuple[np.ndarray, float]:
        """Approximate score of every room and candidate translation, and its error bound.

        Parameters
        ----------
        points : ndarray of shape (n_points, 2), n_points >= 1

        Returns
        -------
        scores : ndarray of shape (n_rooms, (2 n_steps + 1) ** 2)
            Columns in :func:`gslbench.methods.kohonen.fine_shift.candidate_shifts` order.
        bound : float
            |approximate score - exact score| <= bound for every room and candidate translation:
            the mean of the points' slacks (:meth:`anchors`).
        """
        blocks = self.block_sums(points, 1)
        return blocks.sums[0].astype(np.float64) * (self.quantum / len(points)), float(blocks.slack[0]) / len(points)

    @property
    def nbytes(self) -> int:
        """Memory held by the tables and the cell index."""
        c = self.cells
        return int(self.values.nbytes + c.starts.nbytes + c.members.nbytes + c.pairs.nbytes)
