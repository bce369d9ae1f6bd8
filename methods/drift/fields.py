"""Per-room likelihood fields learned from mapped points, and the compiled scoring kernels.

A room's map is a density of sonar points, p(x) = (1 - w) KDE(x) + w / A, with a Gaussian
kernel density estimate of the room's registered training points, an outlier weight ``w`` and a
reference area ``A`` (the paper's 16 m x 12.7 m problem space, §4), so that every room has the
same floor and the log-likelihoods of a cloud under two rooms are comparable. The field stores
``log p - log(w / A)`` >= 0 on a square lattice: a point off the lattice scores 0, the floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.ndimage import gaussian_filter

from gslbench.datasets.characters import SPACE_HEIGHT_M, SPACE_WIDTH_M

#: reference area of the uniform outlier density (the paper's problem space, §4), m^2
REFERENCE_AREA_M2 = SPACE_WIDTH_M * SPACE_HEIGHT_M


@dataclass(frozen=True)
class Field:
    """A log-likelihood field above its floor on a square lattice.

    Attributes
    ----------
    values : ndarray of shape (ny, nx), float64
        ``log p - log floor`` at each cell centre (>= 0).
    x0, y0 : float
        South-west corner of cell (0, 0), metres.
    cell : float
        Cell side, metres.
    floor : float
        ``log(w / A)``, the log-density of a point off the map.
    """

    values: np.ndarray
    x0: float
    y0: float
    cell: float
    floor: float

    def score(self, points: np.ndarray) -> float:
        """Sum over ``points`` (shape (n, 2)) of the field value (0 off the lattice)."""
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
        return float(_sum_values(pts[:, 0], pts[:, 1], 0.0, 0.0, 0.0, self.values, self.x0, self.y0, 1.0 / self.cell))


def build_field(points: np.ndarray, cell: float, bandwidth: float, outlier_weight: float, margin: float,
                weights: np.ndarray | None = None) -> Field:
    """The field of a cloud: a histogram blurred by a Gaussian kernel, mixed with the floor.

    Parameters
    ----------
    points : ndarray of shape (n, 2)
        Registered training points of one room (at least one).
    cell : float
        Lattice spacing, metres.
    bandwidth : float
        Gaussian kernel standard deviation, metres.
    outlier_weight : float
        ``w`` in (0, 1): the share of points expected off the room's structure.
    margin : float
        Metres of lattice kept around the points' bounding box.
    weights : ndarray of shape (n,), optional
        Weight of each point in the density (default: 1 each).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    lo = pts.min(axis=0) - margin
    hi = pts.max(axis=0) + margin
    nx, ny = (np.ceil((hi - lo) / cell).astype(int) + 1).tolist()
    ix = np.clip(((pts[:, 0] - lo[0]) / cell).astype(np.int64), 0, nx - 1)
    iy = np.clip(((pts[:, 1] - lo[1]) / cell).astype(np.int64), 0, ny - 1)
    hist = np.zeros((ny, nx))
    np.add.at(hist, (iy, ix), 1.0 if weights is None else np.asarray(weights, dtype=np.float64))
    density = gaussian_filter(hist, bandwidth / cell, mode="constant")
    density /= density.sum() * cell * cell
    floor = outlier_weight / REFERENCE_AREA_M2
    values = np.log((1.0 - outlier_weight) * density + floor) - np.log(floor)
    return Field(values=values, x0=float(lo[0]), y0=float(lo[1]), cell=float(cell), floor=float(np.log(floor)))


@numba.njit(cache=True)
def _sum_values(px, py, a, tx, ty, values, x0, y0, inv_h):
    """Sum of ``values`` at the points moved by ``R(a) p + t`` (nearest cell; 0 off the lattice)."""
    c, s = np.cos(a), np.sin(a)
    ny, nx = values.shape
    total = 0.0
    for k in range(px.shape[0]):
        x = c * px[k] - s * py[k] + tx
        y = s * px[k] + c * py[k] + ty
        i = int(np.floor((x - x0) * inv_h))
        j = int(np.floor((y - y0) * inv_h))
        if 0 <= i < nx and 0 <= j < ny:
            total += values[j, i]
    return total


@numba.njit(cache=True)
def chain_search(px, py, starts, pivots, base, deltas, prior, window, values, x0, y0, inv_h):
    """Correct the heading of every turn in order, each by the best of ``deltas`` (sequential).

    Leg ``l``'s correction rotates leg ``l`` and every later leg about the leg's pivot (as placed
    by the corrections before it); it is chosen to maximise the field score of the points of
    legs ``l .. l + window - 1`` minus ``prior * delta**2``. A window longer than one leg
    steadies the decision on short legs but judges it partly by later legs whose own turns are
    not corrected yet.

    Parameters
    ----------
    px, py : ndarray of shape (n,)
        Dead-reckoned points in leg order.
    starts : ndarray of shape (n_legs + 1,)
    pivots : ndarray of shape (n_legs, 2)
    base : ndarray of shape (3,)
        ``(angle, tx, ty)`` placing the uncorrected run in the field's frame.
    deltas : ndarray of shape (k,)
        Candidate corrections, radians.
    prior : float
        Penalty per squared radian of correction (score units).
    window : int
        Legs scored per decision (>= 1).
    values, x0, y0, inv_h
        The field (:class:`Field`).

    Returns
    -------
    transforms : ndarray of shape (n_legs, 3)
        ``(angle, tx, ty)`` of every leg.
    """
    n_legs = pivots.shape[0]
    out = np.empty((n_legs, 3))
    a, tx, ty = base[0], base[1], base[2]
    for leg in range(n_legs):
        qx, qy = pivots[leg, 0], pivots[leg, 1]
        c, s = np.cos(a), np.sin(a)
        mqx, mqy = c * qx - s * qy + tx, s * qx + c * qy + ty
        lo, hi = starts[leg], starts[min(leg + window, n_legs)]
        best, best_d = -np.inf, 0.0
        if hi > lo:
            for d in deltas:
                a2 = a + d
                c2, s2 = np.cos(a2), np.sin(a2)
                tx2, ty2 = mqx - (c2 * qx - s2 * qy), mqy - (s2 * qx + c2 * qy)
                sc = _sum_values(px[lo:hi], py[lo:hi], a2, tx2, ty2, values, x0, y0, inv_h) - prior * d * d
                if sc > best:
                    best, best_d = sc, d
        a = a + best_d
        c, s = np.cos(a), np.sin(a)
        tx, ty = mqx - (c * qx - s * qy), mqy - (s * qx + c * qy)
        out[leg, 0], out[leg, 1], out[leg, 2] = a, tx, ty
    return out


@numba.njit(cache=True)
def rigid_search(px, py, base, angles, shifts, values, x0, y0, inv_h):
    """Best of the small moves ``(angle about the points' centroid, shift)`` of a placed cloud.

    Returns the best transform ``(angle, tx, ty)`` (composed with ``base``) and its score.
    """
    c0, s0 = np.cos(base[0]), np.sin(base[0])
    n = px.shape[0]
    qx = np.empty(n)
    qy = np.empty(n)
    for k in range(n):
        qx[k] = c0 * px[k] - s0 * py[k] + base[1]
        qy[k] = s0 * px[k] + c0 * py[k] + base[2]
    cx, cy = qx.mean(), qy.mean()
    best = -np.inf
    ba, btx, bty = base[0], base[1], base[2]
    for a in angles:
        c, s = np.cos(a), np.sin(a)
        rx, ry = cx - (c * cx - s * cy), cy - (s * cx + c * cy)
        for m in range(shifts.shape[0]):
            sc = _sum_values(qx, qy, a, rx + shifts[m, 0], ry + shifts[m, 1], values, x0, y0, inv_h)
            if sc > best:
                best = sc
                # compose: R(a) (R0 p + t0) + r + shift
                ba = base[0] + a
                btx = c * base[1] - s * base[2] + rx + shifts[m, 0]
                bty = s * base[1] + c * base[2] + ry + shifts[m, 1]
    return np.array([ba, btx, bty]), best
