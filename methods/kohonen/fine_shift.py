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

1. :class:`~gslbench.methods.kohonen.fine_shift_table.DistanceTable` stores, per room, the distance to the
   nearest node on a lattice of spacing ``h = step / sub``, so that every candidate translation
   is a whole number of cells;
2. each point is snapped to a lattice *anchor*, and the approximate score of every candidate
   is a sum of table look-ups (one compiled loop for all rooms and translations), kept per
   block of points (:meth:`~gslbench.methods.kohonen.fine_shift_table.DistanceTable.block_sums`);
3. the approximation error of every point is bounded
   (:meth:`~gslbench.methods.kohonen.fine_shift_table.DistanceTable.anchors`), which gives a lower and an upper
   bound on every candidate's exact score, and on each block's share of it; candidates are
   scored, in increasing order of their lower bound, until the next lower bound exceeds the
   best score found. A candidate is scored block by block and dropped as soon as its exact
   partial sum plus the lower bound of its remaining blocks exceeds the best score found (so
   it cannot win or tie). Every candidate that could beat or tie the best is therefore scored
   to the end, exactly (per-point distances from :mod:`gslbench.methods.kohonen.nearest_node`,
   bit-identical to numpy's, averaged as numpy averages them: :mod:`gslbench.methods.exact_sum`),
   so the argmin and its tie-break are the brute force's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numba
import numpy as np

from gslbench.methods.exact_sum import numpy_sum
from gslbench.methods.kohonen.fine_shift_table import DistanceTable
from gslbench.methods.kohonen.nearest_node import shifted_cell_sum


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
    :func:`gslbench.methods.kohonen.nearest_node.compiled_score` computes the same value bit for bit.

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
def _refine(xs: np.ndarray, ys: np.ndarray, fi: np.ndarray, fj: np.ndarray, shifts: np.ndarray, steps: np.ndarray,
            sums: np.ndarray, slack: np.ndarray, quantum: float, block_starts: np.ndarray, nx: np.ndarray,
            ny: np.ndarray, node_starts: np.ndarray, bits: int, ncx: int, ncy: int, pairs: np.ndarray,
            starts: np.ndarray, members: np.ndarray, slots: np.ndarray, dist: np.ndarray,
            out: np.ndarray) -> tuple[int, int]:
    """Score, room by room, the candidates that can win, in increasing order of their lower bound.

    ``xs[r], ys[r]`` are the cloud under rotation r, its points in that rotation's block order,
    and ``fi[r], fj[r]`` their lattice cells; ``sums[r], slack[r]`` its
    :class:`~gslbench.methods.kohonen.fine_shift_table.BlockSums` (so block k of candidate c holds an exact sum
    S_k with ``|S_k - sums[r, k, room, s] * quantum| <= slack[r, k]``, c = r * n_shifts + s).
    Translation s is ``shifts[s]`` metres, ``steps[s]`` lattice steps. Room ``room``'s nodes
    are ``nx, ny[node_starts[room]:node_starts[room + 1]]``, searched through its cell index
    (``bits`` ... ``members``, see :func:`gslbench.methods.kohonen.nearest_node.shifted_cell_sum`).

    Per room: the table bounds every candidate's score from below (L) and above (U); those with
    L above the smallest U cannot win. The others are scored in increasing L, stopping once the
    next L exceeds the best score found (plus its rounding bound, ``best``). A candidate is
    scored block by block with exact per-point distances; after each block, the exact partial
    sum plus the table's lower bound on the blocks still to go bounds its whole score from
    below, and once that bound exceeds ``best`` it cannot win or tie: it is dropped unfinished.
    A finished candidate's score, summed in sequence (within :func:`_sum_error_bound` of the
    exact score), bounds the best from above; its exact score -- numpy's mean of its per-point
    distances in the cloud's own order (point k of rotation r's block order is the cloud's
    point ``slots[r, k]``; ``dist`` is work space of one distance per point) -- goes to
    ``out[room, c]``; the rest of ``out`` is left alone (NaN).

    Returns
    -------
    n_full, n_dropped : int
        Candidates scored to the end, and candidates dropped part-way, all rooms together.
    """
    n_rot, n = xs.shape
    n_blocks = block_starts.shape[0] - 1
    n_rooms, n_shifts = sums.shape[2], shifts.shape[0]
    n_cand = n_rot * n_shifts
    bound = np.zeros(n_rot)  # per rotation: |approximate mean - exact mean| <= bound, every candidate
    for r in range(n_rot):
        for k in range(n_blocks):
            bound[r] += slack[r, k]
        bound[r] /= n
    lower = np.empty(n_cand)
    upper = np.empty(n_cand)
    rest = np.empty(n_blocks)  # rest[k]: lower bound on the exact sum of blocks k + 1 ...
    n_full = n_dropped = 0
    for room in range(n_rooms):
        rx = nx[node_starts[room] : node_starts[room + 1]]
        ry = ny[node_starts[room] : node_starts[room + 1]]
        room_pairs, room_starts = pairs[room], starts[room]
        smallest_upper = np.inf
        for c in range(n_cand):
            r, s = c // n_shifts, c % n_shifts
            total = 0
            for k in range(n_blocks):
                total += sums[r, k, room, s]
            approx = total * quantum / n
            lower[c] = approx - bound[r]
            upper[c] = approx + bound[r]
            smallest_upper = min(smallest_upper, upper[c])
        hopeful = np.flatnonzero(lower <= smallest_upper)
        order = hopeful[np.argsort(lower[hopeful])]
        best = np.inf
        for c in order:
            if lower[c] > best:
                break
            r, s = c // n_shifts, c % n_shifts
            below = 0.0
            for k in range(n_blocks - 1, -1, -1):
                rest[k] = below
                below += sums[r, k, room, s] * quantum - slack[r, k]
            partial = 0.0
            dropped = False
            for k in range(n_blocks):
                b0, b1 = block_starts[k], block_starts[k + 1]
                partial += shifted_cell_sum(xs[r, b0:b1], ys[r, b0:b1], fi[r, b0:b1], fj[r, b0:b1], steps[s, 0],
                                            steps[s, 1], shifts[s, 0], shifts[s, 1], bits, rx, ry, ncx, ncy,
                                            room_pairs, room_starts, members, slots[r, b0:b1], dist)
                if k < n_blocks - 1:
                    floor = (partial + rest[k]) / n
                    # margin: the rounding of the partial sum, of `rest` and of the exact mean,
                    # each bounded via magnitudes (partial / n and the exact mean <= upper[c])
                    if floor - 2.0 * _sum_error_bound(n, upper[c] + abs(rest[k]) / n) > best:
                        dropped = True
                        break
            if dropped:
                n_dropped += 1
                continue
            score = partial / n
            out[room, c] = numpy_sum(dist) / n  # np.mean of the distances: numpy's pairwise sum, then / n
            best = min(best, score + _sum_error_bound(n, score))
            n_full += 1
    return n_full, n_dropped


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
    n_dropped : int
        Candidates whose exact scoring began but stopped part-way, once the points scored so
        far proved that they cannot win.
    """

    scores: np.ndarray
    index: np.ndarray
    n_scored: int
    n_dropped: int


#: Blocks of points a candidate is scored in (see :func:`_refine`): more blocks drop losing
#: candidates earlier, at the cost of more (small) accumulators in the table pass.
N_BLOCKS = 8


def fine_shift_search(
    cloud: np.ndarray,
    nodes_per_room: Sequence[np.ndarray],
    table: DistanceTable,
    shifts: np.ndarray,
    rotations_deg: np.ndarray,
) -> FineShiftResult:
    """Best candidate per room, identical to :func:`brute_force_fine_shift` (same index, same score).

    (1) Table look-ups, summed over blocks of points (:meth:`DistanceTable.block_sums`), bound
    every candidate's score from below and above. (2) One compiled pass (:func:`_refine`)
    scores, per room, the candidates that can still win, block by block, dropping each as soon
    as its exact partial sum plus the table's bound on the rest proves it cannot win or tie;
    the finished ones get a sequential sum, within :func:`_sum_error_bound` of the exact score
    (which bounds the best from above), and their exact score (numpy's mean of the compiled
    per-point distances, which equal numpy's, in the cloud's own point order, by numpy's pairwise
    sum reproduced: :func:`gslbench.methods.exact_sum.numpy_sum`). (3) The lowest exact score
    wins, ties going to the lowest candidate index. Step 2 finds each point's nearest node
    through the table's :class:`~gslbench.methods.kohonen.nearest_node.CellIndex`.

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
    n_rooms, n_shifts, n = len(nodes_per_room), len(shifts), len(cloud)
    turned = np.stack([rotate_about_centroid(cloud, float(a)) for a in rotations_deg])
    blocks = [table.block_sums(pts, N_BLOCKS) for pts in turned]
    xs = np.stack([pts[b.order, 0] for pts, b in zip(turned, blocks)])
    ys = np.stack([pts[b.order, 1] for pts, b in zip(turned, blocks)])
    fi = np.floor((xs - table.origin[0]) / table.step).astype(np.int64)
    fj = np.floor((ys - table.origin[1]) / table.step).astype(np.int64)
    steps = np.rint(shifts / table.step).astype(np.int64)  # exact: shifts are step * integer
    sums = np.stack([b.sums for b in blocks])
    slack = np.stack([b.slack for b in blocks])
    nx = np.concatenate([nodes[:, 0] for nodes in nodes_per_room])
    ny = np.concatenate([nodes[:, 1] for nodes in nodes_per_room])
    node_starts = np.concatenate([[0], np.cumsum([len(nodes) for nodes in nodes_per_room])])
    cells = table.cells
    exact = np.full((n_rooms, len(turned) * n_shifts), np.nan)
    slots = np.stack([b.order for b in blocks])
    n_full, n_dropped = _refine(xs, ys, fi, fj, shifts, steps, sums, slack, table.quantum, blocks[0].block_starts,
                                nx, ny, node_starts, table.cell_bits, cells.shape[0], cells.shape[1], cells.pairs,
                                cells.starts, cells.members, slots, np.empty(n), exact)
    # every candidate that could beat or tie the best was finished, so the best exact score among
    # the finished ones, the lowest index on ties (nanargmin: the first), is the brute force's
    finished = ~np.isnan(exact).all(axis=1)
    best_index = np.where(finished, np.nanargmin(np.where(finished[:, None], exact, np.inf), axis=1), -1).astype(np.int64)
    scores = np.where(finished, exact[np.arange(n_rooms), np.maximum(best_index, 0)], np.inf)
    return FineShiftResult(scores=scores, index=best_index, n_scored=n_full, n_dropped=n_dropped)
