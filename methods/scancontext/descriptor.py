"""2-D Scan Context descriptors (Kim & Kim, "Scan Context: Egocentric Spatial Descriptor for
Place Recognition within 3D Point Cloud Map", IROS 2018), for room characters.

A mapped cloud is binned in polar coordinates around a reference point: ``rings`` equal-width
rings out to ``max_radius`` and ``sectors`` equal angular sectors, sector 0 starting at the
+x axis of the run's dead-reckoning frame and counting counter-clockwise (Kim & Kim §III-A).
Kim & Kim store each bin's largest point height; a 2-D map has no height, so a bin holds its
*occupancy* (1 if any mapped point falls in it) or, as an option, its point count. Points at or
beyond ``max_radius`` are dropped, as in the paper.

- The **ring key** (§III-C, eq. 5) is each ring's share of occupied bins, ``||r_i||_0 / N_s``:
  a rotation only permutes a ring's bins, so the key does not change.
- The **distance** (§III-B, eq. 2-3) between two contexts is one minus the mean cosine
  similarity of their corresponding columns (sectors), minimised over the column shifts of one
  of them. Columns empty in either context are left out of the mean, as in the authors'
  reference implementation; with no column left the distance is 1, its largest value.
"""

from __future__ import annotations

import numpy as np

#: the distance of two contexts that share no non-empty column (cosine distance of
#: non-negative columns lies in [0, 1])
MAX_DISTANCE = 1.0

BIN_VALUES = ("binary", "count")


def scan_context(points: np.ndarray, center: np.ndarray, rings: int, sectors: int, max_radius: float, bin_value: str = "binary") -> np.ndarray:
    """The polar grid of one cloud.

    Parameters
    ----------
    points : ndarray of shape (n_points, 2)
        Mapped points, metres.
    center : ndarray of shape (2,)
        The reference point the grid is centred on.
    rings, sectors : int
        Grid size: rings of width ``max_radius / rings``, sectors of ``360 / sectors`` degrees.
    max_radius : float
        Points at or beyond this distance from ``center`` are dropped, metres.
    bin_value : {"binary", "count"}
        A bin's value: 1 if occupied, or the number of points in it.

    Returns
    -------
    ndarray of shape (rings, sectors), float64
        Row i is ring i (from the centre out), column j is sector j (counter-clockwise from +x).
    """
    offsets = np.asarray(points, dtype=np.float64).reshape(-1, 2) - np.asarray(center, dtype=np.float64)
    radius = np.hypot(offsets[:, 0], offsets[:, 1])
    inside = radius < max_radius
    angle = np.mod(np.arctan2(offsets[inside, 1], offsets[inside, 0]), 2.0 * np.pi)
    ring = np.minimum((radius[inside] * (rings / max_radius)).astype(np.int64), rings - 1)
    sector = (angle * (sectors / (2.0 * np.pi))).astype(np.int64) % sectors
    grid = np.zeros((rings, sectors), dtype=np.float64)
    np.add.at(grid, (ring, sector), 1.0)
    if bin_value == "binary":
        grid = (grid > 0).astype(np.float64)
    return grid


def ring_keys(contexts: np.ndarray) -> np.ndarray:
    """Rotation-invariant ring keys (eq. 5): each ring's share of non-empty bins.

    Parameters
    ----------
    contexts : ndarray of shape (..., rings, sectors)

    Returns
    -------
    ndarray of shape (..., rings)
    """
    return np.count_nonzero(contexts, axis=-1) / contexts.shape[-1]


def shift_distances(query: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Distance of a query to each candidate under every column shift (eq. 2-3).

    Parameters
    ----------
    query : ndarray of shape (rings, sectors)
    candidates : ndarray of shape (n_candidates, rings, sectors)

    Returns
    -------
    ndarray of shape (n_candidates, sectors)
        Entry ``[c, s]`` compares query column ``j`` with candidate column ``(j - s) mod
        sectors`` for every ``j``: it is 0 when the query is candidate ``c`` rotated
        counter-clockwise by ``s`` sectors.
    """
    sectors = query.shape[1]
    q_norm = np.linalg.norm(query, axis=0)
    c_norm = np.linalg.norm(candidates, axis=1)
    q_unit = np.divide(query, q_norm, out=np.zeros_like(query), where=q_norm > 0)
    c_unit = np.divide(candidates, c_norm[:, None, :], out=np.zeros_like(candidates), where=c_norm[:, None, :] > 0)
    # cosine of query column j with candidate column m; which pairs count (both non-empty)
    cosine = np.einsum("rj,crm->cjm", q_unit, c_unit)
    engaged = (q_norm > 0)[None, :, None] & (c_norm > 0)[:, None, :]
    cols = np.arange(sectors)
    paired = (cols[None, :] - cols[:, None]) % sectors  # [s, j]: candidate column paired with query column j
    similarity = cosine[:, cols[None, :], paired].sum(axis=-1)
    count = engaged[:, cols[None, :], paired].sum(axis=-1)
    distance = np.where(count > 0, 1.0 - similarity / np.maximum(count, 1), MAX_DISTANCE)
    return np.clip(distance, 0.0, MAX_DISTANCE)  # rounding can put a perfect match just below 0
