"""Global placement of a cloud in every room's map: rotations x all translations, by FFT.

For each candidate rotation about the cloud's centroid, the rotated cloud is binned on a coarse
lattice and cross-correlated with every room's coarse field at once (FFT): the correlation at a
lag is the cloud's field score for that translation. The best lags of each room give the
candidate placements that :mod:`gslbench.methods.drift.classifier` then refines.
"""

from __future__ import annotations

from dataclasses import dataclass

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
