"""The likelihood-field sensor model (Thrun et al., Probabilistic Robotics §6.4; AMCL's
``likelihood_field``) on an :class:`~gslbench.datasets.floor_plan.OccupancyMap`, with a check
that each beam's path is free.

An echo whose endpoint lies at distance ``d`` from the nearest surface has likelihood
``z_hit * exp(-d^2 / (2 sigma^2)) + z_rand / max_range``, with ``d`` capped at ``max_distance``
(AMCL's ``laser_likelihood_max_dist``) and off the map taken as that cap. The sonar's range
error grows with the range (the corruption scales a range by 1 + e, §2.2.1), so ``sigma`` does
too: ``sigma^2 = sigma_hit^2 + (range * range_sigma)^2``.

The plain likelihood field has no negative information: in a room full of desks every endpoint
is near some surface, so cluttered rooms attract the particles. ``free_checks`` points along
each beam (at ``1/(k+1) .. k/(k+1)`` of its range, short of the echo) must lie in free space;
a beam through a wall or a desk on the plan cannot have made its echo, which then gets only
the random part, ``z_rand / max_range``. A particle off the free space has likelihood 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import ndimage

from gslbench.datasets.floor_plan import OccupancyMap


@dataclass(frozen=True)
class LikelihoodField:
    """Distance from every cell to the nearest surface (metres, capped) and the free cells."""

    distance: np.ndarray
    free: np.ndarray
    plan: OccupancyMap
    max_distance: float

    @classmethod
    def of(cls, plan: OccupancyMap, max_distance: float) -> "LikelihoodField":
        """The field of a floor plan (a Euclidean distance transform of its surfaces)."""
        distance = ndimage.distance_transform_edt(~plan.surface) * plan.resolution
        return cls(np.minimum(distance, max_distance), np.ascontiguousarray(plan.free), plan, max_distance)

    def log_likelihood(self, xy: np.ndarray, heading: np.ndarray, echoes: np.ndarray, sigma_hit: float, range_sigma: float, z_hit: float, z_rand: float, max_range: float, free_checks: int) -> np.ndarray:
        """Log-likelihood of one firing's echoes for every particle (module docstring).

        Parameters
        ----------
        xy : ndarray of shape (n_particles, 2)
        heading : ndarray of shape (n_particles,)
        echoes : ndarray of shape (n_echoes, 2)
            The firing's echoes in the robot frame (x forward, y left).

        Returns
        -------
        ndarray of shape (n_particles,)
            ``-inf`` for a particle off the free space.
        """
        ranges = np.hypot(echoes[:, 0], echoes[:, 1])
        var = sigma_hit**2 + (ranges * range_sigma) ** 2
        return _firing_log_likelihood(
            np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]), np.ascontiguousarray(heading),
            np.ascontiguousarray(echoes[:, 0]), np.ascontiguousarray(echoes[:, 1]), var, self.distance, self.free,
            float(self.plan.origin[0]), float(self.plan.origin[1]), 1.0 / self.plan.resolution, self.max_distance,
            int(free_checks), z_hit, z_rand / max_range,
        )


@njit(cache=True)
def _cell(x, y, x0, y0, inv_res, n_rows, n_cols):
    col = int(math.floor((x - x0) * inv_res))
    row = int(math.floor((y - y0) * inv_res))
    if row < 0 or row >= n_rows or col < 0 or col >= n_cols:
        return -1, -1
    return row, col


@njit(cache=True)
def _firing_log_likelihood(px, py, ph, ex, ey, var, distance, free, x0, y0, inv_res, max_distance, free_checks, z_hit, rand_density):
    n_rows, n_cols = distance.shape
    log_rand = math.log(rand_density)
    out = np.empty(len(px))
    for i in range(len(px)):
        row, col = _cell(px[i], py[i], x0, y0, inv_res, n_rows, n_cols)
        if row < 0 or not free[row, col]:
            out[i] = -np.inf
            continue
        c, s = math.cos(ph[i]), math.sin(ph[i])
        total = 0.0
        for j in range(len(ex)):
            gx = px[i] + c * ex[j] - s * ey[j]
            gy = py[i] + s * ex[j] + c * ey[j]
            blocked = False
            for k in range(1, free_checks + 1):
                f = k / (free_checks + 1.0)
                r, q = _cell(px[i] + f * (gx - px[i]), py[i] + f * (gy - py[i]), x0, y0, inv_res, n_rows, n_cols)
                if r < 0 or not free[r, q]:
                    blocked = True
                    break
            if blocked:
                total += log_rand
                continue
            r, q = _cell(gx, gy, x0, y0, inv_res, n_rows, n_cols)
            d = max_distance if r < 0 else distance[r, q]
            total += math.log(z_hit * math.exp(-0.5 * d * d / var[j]) + rand_density)
        out[i] = total
    return out
