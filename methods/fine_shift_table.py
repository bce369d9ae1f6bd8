"""Lookup tables of the fine-shift search: distance to the nearest map node, sampled on a lattice.

:class:`DistanceTable` gives, for one cloud, an approximate score of every room and every
candidate translation at once (sums of table look-ups), with a proven bound on the error, so
that :func:`methods.fine_shift.fine_shift_search` can discard most candidates without scoring
them and still return exactly the brute force's choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numba
import numpy as np

from methods.nearest_node import CellIndex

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
                n_steps: int, out: np.ndarray) -> None:
    """``out[a, b * n_rooms + room] += values[rho, sigma, ci + a - n, cj + b - n, room]`` over the points.

    ``rows`` is the table viewed as (sub, sub, GX, GY * n_rooms): with rooms the last axis, one
    point's look-ups for a row of translations and every room are one contiguous run (that
    vectorises); the integer sums are exact.
    """
    width = 2 * n_steps + 1
    run = width * n_rooms
    for p in range(ci.shape[0]):
        start = (cj[p] - n_steps) * n_rooms
        i0 = ci[p] - n_steps
        for a in range(width):
            out[a] += rows[rho[p], sigma[p], i0 + a, start : start + run]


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
    cells : methods.nearest_node.CellIndex
        Over the same box: the exact nearest-node search used to score candidates in full.
    """

    values: np.ndarray
    quantum: float
    origin: np.ndarray
    step: float
    sub: int
    n_steps: int
    cells: CellIndex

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
        cells = CellIndex.build(nodes_per_room, origin, (gx * shift_step_m, gy * shift_step_m))
        return cls(values=values, quantum=quantum, origin=origin, step=shift_step_m, sub=sub, n_steps=n_steps, cells=cells)

    def anchors(self, points: np.ndarray) -> tuple[tuple[np.ndarray, ...], float]:
        """Snap points to anchor lattice points and bound the resulting score error.

        For a point p with anchor g and a candidate translation t (a whole number of cells),
        the table holds D(g + t) to within ``quantum / 2``, D being the distance to the nearest
        node. D is 1-Lipschitz, so |D(p + t) - D(g + t)| <= |p - g| =: e_p, and the mean of the
        look-ups differs from the exact score (the mean of D(p + t)) by at most
        mean(e_p) + quantum / 2 (+ 1e-9 m for float64 rounding). The bound holds for every
        candidate translation at once.

        Returns
        -------
        index : tuple of 4 ndarray of shape (n_points,), int64
            ``rho, sigma, I, J`` of each anchor (see the class docstring).
        bound : float
            |approximate score - exact score| <= bound for every candidate translation.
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
        return (rho, sigma, ci, cj), float(e.mean()) + self.quantum / 2 + _ROUNDING_SLACK_M

    def approximate_scores(self, points: np.ndarray) -> tuple[np.ndarray, float]:
        """Approximate score of every room and candidate translation, and its error bound.

        Parameters
        ----------
        points : ndarray of shape (n_points, 2), n_points >= 1

        Returns
        -------
        scores : ndarray of shape (n_rooms, (2 n_steps + 1) ** 2)
            Columns in :func:`methods.fine_shift.candidate_shifts` order.
        bound : float
            See :meth:`anchors`.
        """
        (rho, sigma, ci, cj), bound = self.anchors(points)
        order = np.lexsort((cj, ci, sigma, rho))  # neighbouring look-ups: cache-friendly
        width = 2 * self.n_steps + 1
        n_rooms = self.values.shape[4]
        # int32 sums are exact while n_points * 65535 < 2**31 (and vectorise twice as wide)
        acc = np.zeros((width, width * n_rooms), dtype=np.int32 if len(points) < 2**15 else np.int64)
        rows = self.values.reshape(*self.values.shape[:3], -1)
        _accumulate(rows, n_rooms, rho[order], sigma[order], ci[order], cj[order], self.n_steps, acc)
        scores = acc.reshape(width * width, n_rooms).T.astype(np.float64) * (self.quantum / len(points))
        return scores, bound

    @property
    def nbytes(self) -> int:
        """Memory held by the tables and the cell index."""
        return int(self.values.nbytes + self.cells.starts.nbytes + self.cells.members.nbytes)
