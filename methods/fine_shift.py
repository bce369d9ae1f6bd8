"""Fine shifting (paper §5.1): find the small move of a test cloud that best fits a room's map.

The Kohonen method's second preprocessing step "forces the Kohonen to do recall several times on
sampled and incrementally shifted sonar data until a *best fit* between the Kohonen mesh and sonar
data is found" (§5.1). Here a *candidate* is one rotation of the gross-shifted cloud about its
centroid (0 first, then any extra angles) followed by one translation on a square lattice
``-n*step, ..., 0, ..., n*step`` per axis; its *score* is the mean, over the points, of the
distance to the nearest node of the map (:func:`nearest_node_score`). The best fit is the
candidate of lowest score, ties going to the lowest candidate index (rotation-major, then x
offset, then y offset) -- exactly what ``numpy.argmin`` over a brute-force loop returns
(:func:`brute_force_fine_shift`, the reference).

The fast search (:func:`fine_shift_search`) gives the same candidate and the same score:

1. :class:`~methods.fine_shift_table.DistanceTable` stores, per room, the distance to the
   nearest node on a lattice of spacing ``h = step / sub``, so that every candidate translation
   is a whole number of cells;
2. each point is snapped to a lattice *anchor*, and the approximate score of every candidate
   is a sum of table look-ups (one compiled loop for all rooms and translations);
3. the approximation error is bounded (:meth:`~methods.fine_shift_table.DistanceTable.anchors`),
   which gives a lower and an upper bound on every candidate's exact score; candidates are
   scored in full, in increasing order of their lower bound, until the next lower bound exceeds
   the best score found. Every candidate that could beat or tie the best is therefore scored
   exactly (per-point distances from :mod:`methods.nearest_node`, bit-identical to numpy's,
   averaged by numpy), so the argmin and its tie-break are the brute force's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numba
import numpy as np

from methods.fine_shift_table import DistanceTable
from methods.nearest_node import cell_distances


# ---------------------------------------------------------------------- candidates
def shift_offsets(shift_range_m: float, shift_step_m: float) -> np.ndarray:
    """Translation offsets along one axis: ``step * (-n, ..., n)`` with ``n = floor(range / step)``.

    Parameters
    ----------
    shift_range_m : float
        Largest translation tried, in metres (>= 0).
    shift_step_m : float
        Lattice step, in metres (> 0).

    Returns
    -------
    ndarray of shape (2 n + 1,)
    """
    n = int(math.floor(shift_range_m / shift_step_m + 1e-9))
    return shift_step_m * np.arange(-n, n + 1, dtype=np.float64)


def candidate_shifts(shift_range_m: float, shift_step_m: float) -> np.ndarray:
    """Every candidate translation, x offset major: row ``a * (2n + 1) + b`` is ``(o[a], o[b])``.

    Returns
    -------
    ndarray of shape ((2 n + 1) ** 2, 2)
    """
    o = shift_offsets(shift_range_m, shift_step_m)
    ox, oy = np.meshgrid(o, o, indexing="ij")
    return np.column_stack([ox.ravel(), oy.ravel()])


def candidate_rotations(extra_deg: Sequence[float]) -> np.ndarray:
    """Rotation angles tried, in degrees: 0 first, then each extra angle once, in the given order."""
    angles = [0.0]
    for a in extra_deg:
        if float(a) not in angles:
            angles.append(float(a))
    return np.asarray(angles, dtype=np.float64)


def rotate_about_centroid(points: np.ndarray, angle_deg: float) -> np.ndarray:
    """The cloud turned by ``angle_deg`` (counter-clockwise) about its mean; 0 returns it as is."""
    if angle_deg == 0.0:
        return points
    c = points.mean(axis=0)
    t = math.radians(angle_deg)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    return (points - c) @ rot.T + c


def nearest_node_score(points: np.ndarray, nodes: np.ndarray) -> float:
    """Mean over the points of the Euclidean distance to the nearest node (the exact score).

    One vectorised (n_points x n_nodes) numpy computation: the brute force's scorer.
    :func:`methods.nearest_node.compiled_score` computes the same value bit for bit.

    Parameters
    ----------
    points : ndarray of shape (n_points, 2), n_points >= 1
    nodes : ndarray of shape (n_nodes, 2), n_nodes >= 1
    """
    dx = points[:, 0, None] - nodes[None, :, 0]
    dy = points[:, 1, None] - nodes[None, :, 1]
    return float(np.sqrt((dx * dx + dy * dy).min(axis=1)).mean())


def brute_force_fine_shift(
    cloud: np.ndarray, nodes: np.ndarray, shifts: np.ndarray, rotations_deg: np.ndarray
) -> tuple[float, int]:
    """Reference search: score every candidate, one :func:`nearest_node_score` call each.

    Returns
    -------
    score : float
        The best (lowest) score.
    index : int
        Its candidate index ``rotation_index * len(shifts) + shift_index`` (lowest on ties).
    """
    scores = np.empty(len(rotations_deg) * len(shifts))
    for r, angle in enumerate(rotations_deg):
        turned = rotate_about_centroid(cloud, float(angle))
        for s, shift in enumerate(shifts):
            scores[r * len(shifts) + s] = nearest_node_score(turned + shift, nodes)
    best = int(np.argmin(scores))
    return float(scores[best]), best


# ---------------------------------------------------------------------- search
@numba.njit(cache=True)
def _sum_error_bound(n_points: int, score: float | np.ndarray) -> float | np.ndarray:
    """Bound on |sequential mean - numpy's pairwise mean| of ``n_points`` non-negative values (elementwise).

    Either summation order errs by less than (n - 1) u sum (u = 2**-53); the factor 8 is a
    margin on top of that textbook bound.
    """
    return 8.0 * (n_points + 4) * 2.0**-53 * score + 1e-300


@numba.njit(cache=True)
def _refine(px: np.ndarray, py: np.ndarray, rotation: np.ndarray, shifts: np.ndarray, lower: np.ndarray,
            nx: np.ndarray, ny: np.ndarray, x0: float, y0: float, cell: float, ncy: int, starts: np.ndarray,
            members: np.ndarray, out: np.ndarray) -> int:
    """Score candidates (sorted by lower bound) until a lower bound exceeds the best upper bound.

    ``px[r], py[r]`` are the cloud's coordinates under rotation r; the nodes (nx, ny) are
    searched through the room's cell index (``x0`` ... ``members``, see
    :class:`methods.nearest_node.CellIndex`). Writes candidate c's score, summed in sequence
    (within :func:`_sum_error_bound` of the exact score), to ``out[c]`` and returns how many
    candidates were scored.
    """
    n = px.shape[1]
    xs = np.empty(n)
    ys = np.empty(n)
    dist = np.empty(n)
    best_upper = np.inf
    for c in range(lower.shape[0]):
        if lower[c] > best_upper:
            return c
        r = rotation[c]
        for p in range(n):  # the same additions as `points + shift` in numpy
            xs[p] = px[r, p] + shifts[c, 0]
            ys[p] = py[r, p] + shifts[c, 1]
        cell_distances(xs, ys, nx, ny, x0, y0, cell, ncy, starts, members, dist)
        total = 0.0
        for p in range(n):
            total += dist[p]
        s = total / n
        out[c] = s
        best_upper = min(best_upper, s + _sum_error_bound(n, s))
    return lower.shape[0]


@dataclass(frozen=True)
class FineShiftResult:
    """Best fit of one cloud to each room's map.

    Attributes
    ----------
    scores : ndarray of shape (n_rooms,)
        Exact score of the best candidate (mean distance to the nearest node, metres), equal
        to :func:`nearest_node_score`'s.
    index : ndarray of shape (n_rooms,), int64
        Its candidate index ``rotation_index * n_shifts + shift_index``.
    n_scored : int
        Candidates scored in full (every point's exact nearest-node distance), all rooms
        together; the brute force scores ``n_rooms * n_candidates``.
    """

    scores: np.ndarray
    index: np.ndarray
    n_scored: int


def fine_shift_search(
    cloud: np.ndarray,
    nodes_per_room: Sequence[np.ndarray],
    table: DistanceTable,
    shifts: np.ndarray,
    rotations_deg: np.ndarray,
) -> FineShiftResult:
    """Best candidate per room, identical to :func:`brute_force_fine_shift` (same index, same score).

    Per room: (1) table look-ups bound every candidate's score from below (L) and above (U);
    candidates with L above the smallest U cannot win. (2) The rest are scored, in increasing
    L, by a compiled loop (a sequential sum, within :func:`_sum_error_bound` of the exact
    score), stopping once the next L exceeds the best score found plus that bound. (3) Those
    whose score could still tie or beat the best are scored exactly (numpy's mean of the
    compiled per-point distances, which equal numpy's); the lowest score wins, ties going to
    the lowest candidate index. Steps 2 and 3 find each point's nearest node through the
    table's :class:`~methods.nearest_node.CellIndex`.

    Parameters
    ----------
    cloud : ndarray of shape (n_points, 2), n_points >= 1
        A gross-shifted test cloud.
    nodes_per_room : sequence of ndarray of shape (n_nodes_r, 2)
        The maps the table was built from, in the same order.
    table : DistanceTable
    shifts : ndarray of shape (n_shifts, 2)
        :func:`candidate_shifts` of the table's range and step.
    rotations_deg : ndarray of shape (n_rotations,)
        :func:`candidate_rotations`.
    """
    n_rooms, n_shifts = len(nodes_per_room), len(shifts)
    turned = np.stack([rotate_about_centroid(cloud, float(a)) for a in rotations_deg])
    px, py = np.ascontiguousarray(turned[:, :, 0]), np.ascontiguousarray(turned[:, :, 1])
    lower = np.empty((n_rooms, len(turned) * n_shifts))
    upper = np.empty_like(lower)
    for r, pts in enumerate(turned):
        approx, bound = table.approximate_scores(pts)
        lower[:, r * n_shifts : (r + 1) * n_shifts] = approx - bound
        upper[:, r * n_shifts : (r + 1) * n_shifts] = approx + bound
    all_shifts = np.tile(shifts, (len(turned), 1))
    cells = table.cells
    scores = np.empty(n_rooms)
    best_index = np.empty(n_rooms, dtype=np.int64)
    n_scored = 0
    for room in range(n_rooms):
        lo = lower[room]
        hopeful = np.flatnonzero(lo <= upper[room].min())
        order = hopeful[np.argsort(lo[hopeful], kind="stable")]
        approx_exact = np.empty(len(order))
        nodes = nodes_per_room[room]
        nx, ny = (np.ascontiguousarray(nodes[:, k]) for k in (0, 1))
        index = (cells.origin[0], cells.origin[1], cells.cell_m, cells.shape[1], cells.starts[room], cells.members)
        done = _refine(px, py, order // n_shifts, all_shifts[order], lo[order], nx, ny, *index, approx_exact)
        order, approx_exact = order[:done], approx_exact[:done]
        margin = _sum_error_bound(len(cloud), approx_exact)
        ceiling = (approx_exact + margin).min()
        best, best_k = np.inf, -1
        dist = np.empty(len(cloud))
        for k in np.sort(order[approx_exact - margin <= ceiling]):
            moved = turned[k // n_shifts] + shifts[k % n_shifts]
            cells.distances(room, np.ascontiguousarray(moved[:, 0]), np.ascontiguousarray(moved[:, 1]), nx, ny, dist)
            s = float(dist.mean())  # numpy's own mean of numpy-identical distances: the exact score
            if s < best:  # ascending k: a tie keeps the lower index
                best, best_k = s, int(k)
        n_scored += done
        scores[room], best_index[room] = best, best_k
    return FineShiftResult(scores=scores, index=best_index, n_scored=n_scored)
