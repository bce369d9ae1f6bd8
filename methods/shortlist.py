"""A shortlist of rooms before the expensive per-room search (issue 15: recall that does not grow linearly).

Matching a test run against every room's map costs time linear in the number of rooms N.
A *shortlist* stage first ranks the rooms by a cheap descriptor of the run and hands only the
``k`` likeliest to the full search (driftmatch's alignment, the Kohonen's fine shift).

**Descriptor** (:func:`run_descriptor`): two cumulative histograms of a run's mapped points,
both invariant to any rotation and translation of the run (so to the lost robot's unknown
heading and to gross shifting):

- the *ring* part: the distances of the points from their centroid (a ring histogram around
  the centroid), as a cumulative distribution sampled every ``RING_STEP_M`` up to ``RING_MAX_M``;
- the *pair* part: the distances between pairs of points (the D2 shape distribution of Osada et
  al., "Shape distributions", ACM TOG 2002), of at most ``PAIR_POINTS`` points taken at an even
  stride, sampled every ``PAIR_STEP_M`` up to ``PAIR_MAX_M``. It does not depend on the
  centroid, which moves with how much of a room a run happened to see.

Cumulative rather than plain histograms: the Euclidean distance of two sampled CDFs is an
L2 Cramér-von Mises-like distance, so a range off by a little costs a little instead of
moving a count to another bin. Neither part is the paper's: it has no shortlist.

**Index** (:class:`RoomIndex`): every training run's descriptor with its room. A room's distance
to a query is its nearest training run's (one-nearest-neighbour per room); the shortlist is the
``k`` rooms of smallest distance (ties to the lower room index). The distances to all training
descriptors are computed exactly, one small matrix product: linear in N, but about a microsecond
per room, against milliseconds per room for the full search it saves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gslbench.datasets.source import UNKNOWN

#: ring part: distances from the centroid, cumulative distribution sampled at these radii (metres)
RING_STEP_M = 0.5
RING_MAX_M = 16.0
#: pair part: distances between points (D2), cumulative distribution sampled at these distances (metres)
PAIR_STEP_M = 0.5
PAIR_MAX_M = 20.5
#: most points whose pairwise distances the pair part uses (every k-th point of the run)
PAIR_POINTS = 256

RING_EDGES = np.arange(RING_STEP_M, RING_MAX_M + 1e-9, RING_STEP_M)
PAIR_EDGES = np.arange(PAIR_STEP_M, PAIR_MAX_M + 1e-9, PAIR_STEP_M)
#: length of a descriptor
DESCRIPTOR_SIZE = len(RING_EDGES) + len(PAIR_EDGES)


def _cdf(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Share of ``values`` at or below each edge (zeros when there are none)."""
    if len(values) == 0:
        return np.zeros(len(edges))
    return np.searchsorted(np.sort(values), edges, side="right") / len(values)


def run_descriptor(points: np.ndarray) -> np.ndarray:
    """The rotation- and translation-invariant descriptor of one run's mapped points (module docstring).

    Parameters
    ----------
    points : ndarray of shape (n, 2)
        Mapped points, any frame (dead reckoning or gross-shifted); an empty run gives zeros.

    Returns
    -------
    ndarray of shape (DESCRIPTOR_SIZE,)
        The ring part's CDF, then the pair part's.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return np.zeros(DESCRIPTOR_SIZE)
    ring = np.hypot(*(pts - pts.mean(axis=0)).T)
    sample = pts[:: max(1, -(-len(pts) // PAIR_POINTS))]
    i, j = np.triu_indices(len(sample), k=1)
    pairs = np.hypot(*(sample[i] - sample[j]).T)
    return np.concatenate([_cdf(ring, RING_EDGES), _cdf(pairs, PAIR_EDGES)])


@dataclass(frozen=True)
class RoomIndex:
    """Training runs' descriptors, by room, and the ranking of rooms for a query (module docstring).

    Attributes
    ----------
    descriptors : ndarray of shape (n_runs, DESCRIPTOR_SIZE)
    rooms : ndarray of shape (n_runs,), int64
        The room index (0 .. n_rooms - 1) of each training run.
    n_rooms : int
    """

    descriptors: np.ndarray
    rooms: np.ndarray
    n_rooms: int

    @classmethod
    def build(cls, clouds: list[np.ndarray], rooms: np.ndarray, n_rooms: int) -> "RoomIndex":
        """The index of training clouds whose room indices are ``rooms`` (every room needs one run)."""
        rooms = np.asarray(rooms, dtype=np.int64)
        return cls(np.stack([run_descriptor(c) for c in clouds]) if clouds else np.zeros((0, DESCRIPTOR_SIZE)),
                   rooms, int(n_rooms))

    def room_distances(self, queries: np.ndarray) -> np.ndarray:
        """Distance of each query descriptor to each room's nearest training run, shape (n_queries, n_rooms)."""
        q = np.atleast_2d(np.asarray(queries, dtype=np.float64))
        d2 = (q**2).sum(axis=1)[:, None] - 2.0 * q @ self.descriptors.T + (self.descriptors**2).sum(axis=1)[None]
        out = np.full((len(q), self.n_rooms), np.inf)
        np.minimum.at(out.T, self.rooms, np.sqrt(np.maximum(d2, 0.0)).T)
        return out

    def shortlist(self, queries: np.ndarray, k: int) -> np.ndarray:
        """The ``k`` likeliest rooms of each query, best first, shape (n_queries, min(k, n_rooms)), int64."""
        dist = self.room_distances(queries)
        k = min(int(k), self.n_rooms)
        return np.argsort(dist, axis=1, kind="stable")[:, :k].astype(np.int64)


def shortlist_size(shortlist: int, n_rooms: int) -> int:
    """Rooms the full search visits: ``n_rooms`` when ``shortlist`` is 0 (exhaustive) or at least ``n_rooms``."""
    return n_rooms if shortlist <= 0 else min(int(shortlist), n_rooms)


def shortlist_recall(shortlists: np.ndarray, y_true: np.ndarray) -> float | None:
    """recall@k: the share of sets whose true class is in their shortlist.

    Parameters
    ----------
    shortlists : ndarray of shape (n_sets, k)
        Class labels, as a method's ``shortlists(X)`` returns them.
    y_true : ndarray of shape (n_sets,)
        True labels; sets of a class withheld from training (label ``UNKNOWN``, -1) are left out.

    Returns
    -------
    float or None
        None when no set has a trained class.
    """
    y = np.asarray(y_true)
    lists = np.asarray(shortlists)
    if lists.ndim != 2 or lists.shape[0] != len(y):
        raise ValueError(f"shortlists of shape {lists.shape} for {len(y)} sets; expected (n_sets, k)")
    known = y != UNKNOWN
    if not known.any():
        return None
    return float(np.mean((lists[known] == y[known, None]).any(axis=1)))
