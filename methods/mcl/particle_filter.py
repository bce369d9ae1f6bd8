"""Augmented Monte Carlo localization of one run on a floor plan (Thrun et al., Probabilistic
Robotics, table 8.3; the recovery of ROS AMCL with ``alpha_slow`` and ``alpha_fast``).

- **Initialisation**: particles uniform over the free space of the whole floor plan's rooms
  (free cells with a room, at least ``clearance`` from a surface: the robot is a disc), headings
  uniform (a kidnapped robot) or the robot's believed start heading.
- **Motion** (:mod:`gslbench.methods.mcl.odometry`): the corruption the robot suffers (§2.2.2)
  is the model: every turn gets a heading error of spread ``rotation_sigma``, every leg a length
  scale ``1 + e`` of spread ``translation_sigma`` (one scale per particle and leg), both
  truncated at 3 sigma like the simulator's 6-sigma Gaussians; plus a small jitter per step.
- **Sensor**: each firing's echoes weigh the particles through the likelihood field
  (:mod:`gslbench.methods.mcl.sensor`).
- **Resampling**: low-variance (systematic) after each firing with echoes; a share
  ``max(0, 1 - w_fast / w_slow)`` of the particles is drawn afresh from the free space, where
  ``w_slow`` and ``w_fast`` are AMCL's slow and fast averages of the mean particle likelihood.
  Firings have different numbers of echoes, so that likelihood is taken per echo (the geometric
  mean over a firing's echoes), which keeps the averages comparable from firing to firing.

At the end, each room's weight is the weight of the particles on its free space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp

from gslbench.methods.mcl.odometry import Firings
from gslbench.methods.mcl.sensor import LikelihoodField


@dataclass(frozen=True)
class FilterSettings:
    """The filter's parameters (see :class:`gslbench.methods.mcl.classifier.MCLClassifier`)."""

    particles: int
    rotation_sigma: float
    translation_sigma: float
    jitter_m: float
    jitter_rad: float
    sigma_hit: float
    range_sigma: float
    z_hit: float
    z_rand: float
    max_range: float
    alpha_slow: float
    alpha_fast: float
    uniform_heading: bool
    free_checks: int


@dataclass(frozen=True)
class Belief:
    """The particles at the end of a run.

    Attributes
    ----------
    room_weights : ndarray of shape (n_rooms,)
        The weight of the particles on each room's free space (the rest is off the plan).
    xy : ndarray of shape (n_particles, 2)
    heading : ndarray of shape (n_particles,)
    weights : ndarray of shape (n_particles,)
        Normalised.
    """

    room_weights: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    weights: np.ndarray


@dataclass(frozen=True)
class FreeSpace:
    """Where particles may start: the centres of the free cells far enough from any surface."""

    xy: np.ndarray
    cell: float

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` positions uniform over the free space, shape (n, 2)."""
        pick = rng.integers(0, len(self.xy), n)
        return self.xy[pick] + rng.uniform(-0.5 * self.cell, 0.5 * self.cell, (n, 2))


def low_variance_resample(weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``n`` particles drawn by systematic resampling (table 4.4): one random offset,
    then ``n`` equally spaced pointers into the cumulative weights."""
    cumulative = np.cumsum(weights / weights.sum())
    cumulative[-1] = 1.0
    pointers = (rng.uniform(0.0, 1.0 / n) + np.arange(n) / n)
    return np.searchsorted(cumulative, pointers, side="right").clip(0, len(weights) - 1)


def _truncated_normal(rng: np.random.Generator, sigma: float, n: int) -> np.ndarray:
    return np.clip(rng.normal(0.0, 1.0, n), -3.0, 3.0) * sigma


def localize(run: Firings, field: LikelihoodField, free: FreeSpace, s: FilterSettings, rng: np.random.Generator) -> Belief:
    """Run the filter over one run; the particles at its end and each room's weight."""
    n = s.particles

    def fresh(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        heading = rng.uniform(-np.pi, np.pi, k) if s.uniform_heading else np.full(k, run.start_heading)
        return free.sample(k, rng), heading, 1.0 + _truncated_normal(rng, s.translation_sigma, k)

    xy, heading, scale = fresh(n)
    log_w = np.full(n, -np.log(n))
    w_slow = w_fast = 0.0
    for t in range(run.n_firings):
        if t > 0:
            step = t - 1
            if run.turned[step]:
                heading = heading + _truncated_normal(rng, s.rotation_sigma, n)
                scale = 1.0 + _truncated_normal(rng, s.translation_sigma, n)
            heading = heading + run.rot1[step]
            length = run.trans[step] * scale + rng.normal(0.0, s.jitter_m, n) * (run.trans[step] > 0)
            xy = xy + length[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
            heading = heading + run.rot2[step] + rng.normal(0.0, s.jitter_rad, n)
        echoes = run.echoes[run.offsets[t] : run.offsets[t + 1]]
        if len(echoes) == 0:
            continue
        ll = field.log_likelihood(xy, heading, echoes, s.sigma_hit, s.range_sigma, s.z_hit, s.z_rand, s.max_range, s.free_checks)
        on_plan = np.isfinite(ll)
        if not on_plan.any():  # every particle has left the free space: start afresh
            xy, heading, scale = fresh(n)
            log_w = np.full(n, -np.log(n))
            continue
        log_w = log_w + ll
        log_w -= logsumexp(log_w)
        per_echo = np.zeros(n)
        per_echo[on_plan] = np.exp(ll[on_plan] / len(echoes))
        w_avg = float(np.mean(per_echo))
        w_slow = w_avg if w_slow == 0.0 else w_slow + s.alpha_slow * (w_avg - w_slow)
        w_fast = w_avg if w_fast == 0.0 else w_fast + s.alpha_fast * (w_avg - w_fast)
        keep = low_variance_resample(np.exp(log_w), n, rng)
        xy, heading, scale = xy[keep], heading[keep], scale[keep]
        n_random = rng.binomial(n, max(0.0, 1.0 - w_fast / w_slow)) if w_slow > 0 else 0
        if n_random:
            slots = rng.choice(n, n_random, replace=False)
            xy[slots], heading[slots], scale[slots] = fresh(n_random)
        log_w = np.full(n, -np.log(n))
    room = field.plan.room_of(xy)
    on_plan = room >= 0
    weights = np.exp(log_w)
    return Belief(np.bincount(room[on_plan], weights=weights[on_plan], minlength=len(field.plan.rooms)), xy, heading, weights)
