"""Plane geometry of rooms: polygons, segments, intersections and point tests (numpy).

Used for room validation, furniture changes and tests: small inputs, clarity first. The
compiled ray caster lives in :mod:`gslbench.datasets.simulator.sonar`, the planner's grid in :mod:`gslbench.datasets.simulator.cspace`.
"""

from __future__ import annotations

import numpy as np


def polygon_edges(polygon: np.ndarray) -> np.ndarray:
    """The closed polygon's edges as segments.

    Parameters
    ----------
    polygon : ndarray of shape (n, 2)
        Vertices in order (the last vertex connects back to the first).

    Returns
    -------
    ndarray of shape (n, 4)
        Rows ``x0, y0, x1, y1``.
    """
    p = np.asarray(polygon, dtype=np.float64)
    return np.hstack([p, np.roll(p, -1, axis=0)])


def signed_area(polygon: np.ndarray) -> float:
    """Shoelace area, positive for counter-clockwise vertex order."""
    p = np.asarray(polygon, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def segment_intersections(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which segments of ``a`` touch or cross which of ``b`` (collinear overlaps included).

    Parameters
    ----------
    a : ndarray of shape (n, 4)
    b : ndarray of shape (m, 4)

    Returns
    -------
    hit : ndarray of shape (n, m), bool
    point : ndarray of shape (n, m, 2)
        A point where they meet (the crossing point, or an endpoint for collinear overlaps).
    """
    a = np.asarray(a, dtype=np.float64)[:, None, :]
    b = np.asarray(b, dtype=np.float64)[None, :, :]
    px, py = a[..., 0], a[..., 1]
    rx, ry = a[..., 2] - px, a[..., 3] - py
    qx, qy = b[..., 0], b[..., 1]
    sx, sy = b[..., 2] - qx, b[..., 3] - qy
    denom = _cross(rx, ry, sx, sy)
    wx, wy = qx - px, qy - py
    scale = np.maximum(np.hypot(rx, ry) * np.hypot(sx, sy), 1e-300)
    parallel = np.abs(denom) <= 1e-12 * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(parallel, 0.0, _cross(wx, wy, sx, sy) / np.where(parallel, 1.0, denom))
        u = np.where(parallel, 0.0, _cross(wx, wy, rx, ry) / np.where(parallel, 1.0, denom))
    eps = 1e-12
    crossing = ~parallel & (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)
    # collinear: both on one line and their projections on it overlap
    collinear = parallel & (np.abs(_cross(wx, wy, rx, ry)) <= 1e-12 * np.maximum(np.hypot(rx, ry) ** 2, 1e-300))
    rr = np.maximum(rx * rx + ry * ry, 1e-300)
    t0 = (wx * rx + wy * ry) / rr
    t1 = ((qx + sx - px) * rx + (qy + sy - py) * ry) / rr
    lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
    overlap = collinear & (hi >= -eps) & (lo <= 1 + eps)
    tc = np.where(overlap, np.clip(np.maximum(lo, 0.0), 0.0, 1.0), t)
    point = np.stack([px + tc * rx, py + tc * ry], axis=-1)
    return crossing | overlap, point


def self_intersection(polygon: np.ndarray) -> tuple[float, float] | None:
    """A point where two non-adjacent edges of the polygon meet, or ``None`` if it is simple.

    Adjacent edges may share their common vertex only; overlapping adjacent edges (a spike)
    count as an intersection too.
    """
    edges = polygon_edges(polygon)
    n = len(edges)
    hit, point = segment_intersections(edges, edges)
    idx = np.arange(n)
    hit[idx, idx] = False
    nxt = (idx + 1) % n
    # adjacent edges share one vertex by construction: only a collinear fold-back is an error
    for i in range(n):
        j = nxt[i]
        a, b = edges[i], edges[j]
        da, db = a[2:] - a[:2], b[2:] - b[:2]
        folded = abs(da[0] * db[1] - da[1] * db[0]) <= 1e-12 * np.hypot(*da) * np.hypot(*db) and np.dot(da, db) < 0
        hit[i, j] = hit[j, i] = bool(folded)
        if folded:
            point[i, j] = point[j, i] = a[2:]
    iu = np.argwhere(np.triu(hit))
    if len(iu) == 0:
        return None
    i, j = iu[0]
    return float(point[i, j, 0]), float(point[i, j, 1])


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd test of each point against a polygon (points on an edge may go either way).

    Parameters
    ----------
    points : ndarray of shape (n, 2)
    polygon : ndarray of shape (m, 2)

    Returns
    -------
    ndarray of shape (n,), bool
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    e = polygon_edges(polygon)
    x, y = pts[:, 0:1], pts[:, 1:2]
    y0, y1 = e[None, :, 1], e[None, :, 3]
    x0, x1 = e[None, :, 0], e[None, :, 2]
    straddle = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return np.count_nonzero(straddle & (x < xc), axis=1) % 2 == 1


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Euclidean distance of every point to every segment.

    Parameters
    ----------
    points : ndarray of shape (n, 2)
    segments : ndarray of shape (m, 4)

    Returns
    -------
    ndarray of shape (n, m)
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)[:, None, :]
    s = np.asarray(segments, dtype=np.float64)[None, :, :]
    a, d = s[..., :2], s[..., 2:] - s[..., :2]
    dd = np.maximum(np.sum(d * d, axis=-1), 1e-300)
    t = np.clip(np.sum((pts - a) * d, axis=-1) / dd, 0.0, 1.0)
    foot = a + t[..., None] * d
    return np.hypot(*(pts - foot).transpose(2, 0, 1))
