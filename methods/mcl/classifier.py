"""Monte Carlo localization with the floor plan (issues 16, 22): an upper reference, not a competitor.

A robot that knows the building's floor plan localizes with a particle filter per room of the
plan (:mod:`gslbench.methods.mcl.particle_filter`), fed with the run's dead-reckoned odometry and
its sonar echoes. The predicted room is the one with the most evidence (its tempered log
marginal likelihood of the run's echoes); its score is that evidence per echo, comparable from
run to run, so a low top score can reject an unknown room.

It declares ``knows = {"floor_plan"}``: ``fit`` must be given the
:class:`~gslbench.datasets.floor_plan.OccupancyMap` (``fit(X, y, floor_plan=...)``), which the
paper's methods never see; it learns nothing from the training runs. Its results belong in a
table of their own ("with the floor plan"). The defaults' provenance: ``docs/mcl.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar, Sequence

import numpy as np
from scipy import ndimage

from gslbench.datasets.dataset import Run
from gslbench.datasets.errors import InputError
from gslbench.datasets.floor_plan import OccupancyMap, check_floor_plan
from gslbench.methods.base import Method
from gslbench.methods.mcl.odometry import Firings, firings
from gslbench.methods.constraints import RANDOM_STATE, Integer, Options, Real
from gslbench.methods.search_space import FloatRange, IntRange

if TYPE_CHECKING:  # numba kernels, imported when first needed (`gslbench methods` stays fast)
    from gslbench.methods.mcl.particle_filter import Belief, FilterSettings

HEADINGS = ("believed", "uniform")
#: a room without a start cell gets this score (never predicted, finite for the report's scores)
NO_ROOM_SCORE = -1e9


class MCLClassifier(Method):
    """Monte Carlo localization on the floor plan, one filter per room (module docstring).

    Parameters
    ----------
    particles : int
        The initial particle count, over all rooms (each room its share of the free area).
        Default 20000: fixed by design, the largest count within the cost target (1 s per run on
        one core) in the first check; the studies sweep it (2k-50k).
    tracking_particles : int
        Particles over all rooms in play after ``shrink_after`` firings (large-then-shrink).
        Default 2000: tuning study (tied at 100 % with 4000; the rule takes the cheaper).
    shrink_after : int
        Firings before the shrink. Default 3: fixed by design, because by then the believed
        heading and three firings of echoes have ruled out most start positions (issue 22's
        check, 50k shrunk to 2k after 3 firings), and the cost target leaves no room for more.
    rotation_noise_deg, translation_noise : float
        The corruption the motion model assumes, as the simulator states it (C_r degrees per
        turn, C_t a fraction: 3 sigma of a truncated Gaussian, §2.2.2). Defaults 18 and 0.10:
        fixed by design, because they are the studies' test corruption and the harness does not
        hand a method the corruption of its test sets.
    sigma_hit_m, sigma_range : float
        The sensor model's spread, ``sigma^2 = sigma_hit_m^2 + (sigma_range * range)^2``
        (:mod:`gslbench.methods.mcl.sensor`). Defaults 0.049 m and 0.131: fitted to the echo
        errors of tuning seeds 90-99 at the test corruption (``reports/tuning/mcl/echo_errors``).
    z_rand : float
        Share of outlier echoes. Default 0.06: fitted with the spreads (same report).
    max_distance_m : float
        Distances to the nearest surface are capped here (AMCL's ``laser_likelihood_max_dist``);
        the outliers are uniform over [0, max_distance_m]. Default 2 m: fixed by design (AMCL's).
    free_checks : int
        Points checked along each echo's beam; a beam through a surface of the plan gets only
        the outlier part. Default 3: fixed by design (issue 16: without it cluttered rooms draw
        every run).
    echo_offset_m : float
        Each echo's endpoint is placed this much farther along its beam before its distance to
        the plan's surfaces is read (:mod:`gslbench.methods.mcl.sensor`: the nearest echo of the
        cone, placed on the axis, lies short of the wall, and the plan's surface cells half a
        cell beyond it). Default 0.1 m: of 0.05 and 0.1 m, the better on tuning seeds 90-94
        (Freiburg52 and Freiburg101, doors closed and open, 2 test sets per room); held out on
        tuning seeds 95-97 (doors closed) it takes Freiburg52 from 72.2 to 85.2 % and
        Freiburg101 from 64.8 to 88.9 %, the ten rooms unchanged (60 of 60). 0 is the model
        before; the spread (``sigma_hit_m``, ``sigma_range``, ``z_rand``) stays its fit at 0.
    temper : float
        Power to which a firing's likelihood is raised (its ~24 echoes are far from
        independent): tempered, every echo kept. Default 0.05: tuning study (tied at 100 % with
        0.1; the rule takes the stronger tempering).
    ess_threshold : float
        A room's particles are resampled when their effective sample size falls below this share
        of their count. Default 0.5: fixed by design (the usual choice, Doucet & Johansen 2009).
    prune_nats : float
        A room whose evidence is this far below the best room's is dropped. Default 30: fixed by
        design, because e^-30 is far below any rate the benchmark can measure.
    alpha_slow, alpha_fast : float
        AMCL's recovery injection rates; 0 and 0 (the default): off, as in ROS amcl (issue 22:
        injection destroys correct tracks). Fixed by design.
    jitter_m, jitter_deg : float
        Extra noise per odometry step (keeps resampled copies apart). Defaults 0.02 m, 0.5 deg:
        fixed by design (a fifth of a 0.1 m plan cell).
    clearance_m : float
        Particles start at least this far from any surface. Default 0.25 m: fixed by design,
        the simulator's robot radius (``ExplorationSpec.robot_radius_m``).
    initial_heading : {"believed", "uniform"}
        Start headings within ``start_heading_bound_deg`` of the robot's dead-reckoned start
        heading (default), or uniform (the kidnapped variant, reported apart).
    start_heading_bound_deg : float
        The start heading error the corruption allows. Default 0: fixed by design, the
        datasets' ``start_heading_error_deg`` default (``DatasetSpec``: the dead-reckoned start
        heading is the true one); the harness does not hand it to a method, so a study that sets
        ``start_heading_error_deg`` sets this too.
    random_state : int or None
        Seed of the filter's draws (default 0, like every method's: two fits with the defaults agree;
        the harness seeds it per cell). None draws fresh entropy.

    Attributes
    ----------
    classes_ : ndarray of shape (n_rooms,)
    field_ : LikelihoodField
    free_ : FreeSpace
    """

    knows: ClassVar[frozenset[str]] = frozenset({"floor_plan"})
    runtime_imports: ClassVar[tuple[str, ...]] = ("gslbench.methods.mcl.sensor", "gslbench.methods.mcl.particle_filter")

    def __init__(
        self,
        particles: int = 20000,
        tracking_particles: int = 2000,
        shrink_after: int = 3,
        rotation_noise_deg: float = 18.0,
        translation_noise: float = 0.10,
        sigma_hit_m: float = 0.049,
        sigma_range: float = 0.131,
        z_rand: float = 0.06,
        max_distance_m: float = 2.0,
        free_checks: int = 3,
        echo_offset_m: float = 0.1,
        temper: float = 0.05,
        ess_threshold: float = 0.5,
        prune_nats: float = 30.0,
        alpha_slow: float = 0.0,
        alpha_fast: float = 0.0,
        jitter_m: float = 0.02,
        jitter_deg: float = 0.5,
        clearance_m: float = 0.25,
        initial_heading: str = "believed",
        start_heading_bound_deg: float = 0.0,
        random_state: int | None = 0,
    ) -> None:
        self.particles = particles
        self.tracking_particles = tracking_particles
        self.shrink_after = shrink_after
        self.rotation_noise_deg = rotation_noise_deg
        self.translation_noise = translation_noise
        self.sigma_hit_m = sigma_hit_m
        self.sigma_range = sigma_range
        self.z_rand = z_rand
        self.max_distance_m = max_distance_m
        self.free_checks = free_checks
        self.echo_offset_m = echo_offset_m
        self.temper = temper
        self.ess_threshold = ess_threshold
        self.prune_nats = prune_nats
        self.alpha_slow = alpha_slow
        self.alpha_fast = alpha_fast
        self.jitter_m = jitter_m
        self.jitter_deg = jitter_deg
        self.clearance_m = clearance_m
        self.initial_heading = initial_heading
        self.start_heading_bound_deg = start_heading_bound_deg
        self.random_state = random_state

    parameter_constraints = {
        "particles": [Integer(1)], "tracking_particles": [Integer(1)], "shrink_after": [Integer(0)], "free_checks": [Integer(0)],
        **{name: [Real(0)] for name in ("rotation_noise_deg", "translation_noise", "sigma_range", "jitter_m", "jitter_deg", "echo_offset_m",
                                         "clearance_m", "prune_nats")},
        **{name: [Real(0, closed="neither")] for name in ("sigma_hit_m", "max_distance_m")},
        "z_rand": [Real(0, 1, closed="left")], "temper": [Real(0, 1, closed="right")], "ess_threshold": [Real(0, 1)],
        "start_heading_bound_deg": [Real(0, 180)],
        "alpha_slow": [Real(0, 1)], "alpha_fast": [Real(0, 1)],
        "initial_heading": [Options(*HEADINGS)],
        "random_state": RANDOM_STATE,
    }
    #: what a tuning study searches (issue 26): the filter and its likelihood, around the
    #: defaults of issue 22. Fixed by design: the motion noise (the corruption the robot is told),
    #: the echo model's spread and outlier share (fitted to the measured echo errors of the tuning
    #: seeds, docs/mcl.md), recovery (off: one filter per room, docs/mcl.md)
    search_space = {
        "particles": IntRange(5000, 40000, log=True),
        "tracking_particles": IntRange(500, 8000, log=True),
        "temper": FloatRange(0.02, 0.5, log=True),
        "echo_offset_m": FloatRange(0.0, 0.3),
        "max_distance_m": FloatRange(0.5, 3.0),
        "free_checks": IntRange(0, 6),
        "clearance_m": FloatRange(0.1, 0.4),
    }

    # ------------------------------------------------------------------ validation
    def check_params(self) -> None:
        """The constraints table, then AMCL's order of the two averages' rates (recovery on)."""
        super().check_params()
        if (self.alpha_slow or self.alpha_fast) and not self.alpha_slow < self.alpha_fast:
            raise InputError(f"alpha_slow = {self.alpha_slow!r}, alpha_fast = {self.alpha_fast!r}: need "
                             "0 <= alpha_slow < alpha_fast <= 1 (AMCL: 0.001, 0.1), or both 0 (no recovery)")

    # ------------------------------------------------------------------ phases
    def prepare(self, runs: Sequence[Run]) -> list[Firings]:
        """Each run's odometry steps and robot-frame echoes."""
        return [firings(run) for run in runs]

    def fit(self, X: Sequence[Firings], y: np.ndarray, floor_plan: OccupancyMap | None = None) -> "MCLClassifier":
        """Take the floor plan (nothing is learnt from the training runs).

        Parameters
        ----------
        X : list of Firings
            Unused but for its length (the training runs).
        y : ndarray of shape (n_sets,)
            Room labels, indices into ``floor_plan.rooms``.
        floor_plan : OccupancyMap
            The room set's occupancy map.
        """
        self.check_params()
        y = np.asarray(y)
        floor_plan = check_floor_plan("mcl", floor_plan, y)
        self.classes_ = np.unique(y)
        from gslbench.methods.mcl.sensor import LikelihoodField

        self.field_ = LikelihoodField.of(floor_plan, float(self.max_distance_m))
        clearance = ndimage.distance_transform_edt(floor_plan.free) * floor_plan.resolution
        # particles start in the rooms only: free cells outside every room (room -1: a building's
        # left-out rooms and corridors, seen through open doors) are where the robot never is
        rows, cols = np.nonzero(floor_plan.free & (floor_plan.room >= 0) & (clearance >= self.clearance_m))
        if len(rows) == 0:
            raise InputError(f"fit: no free cell of the floor plan's rooms is {self.clearance_m} m from a surface; lower clearance_m")
        centres = np.column_stack([cols + 0.5, rows + 0.5]) * floor_plan.resolution + np.asarray(floor_plan.origin)
        from gslbench.methods.mcl.particle_filter import FreeSpace

        self.free_ = FreeSpace(centres, floor_plan.room[rows, cols].astype(np.int64), floor_plan.resolution, len(floor_plan.rooms))
        return self

    def settings(self) -> "FilterSettings":
        """The filter's settings from the parameters."""
        from gslbench.methods.mcl.particle_filter import FilterSettings
        from gslbench.methods.mcl.sensor import SensorModel

        return FilterSettings(
            initial_particles=int(self.particles), particles=int(self.tracking_particles), shrink_after=int(self.shrink_after),
            rotation_sigma=np.radians(self.rotation_noise_deg) / 3.0, translation_sigma=self.translation_noise / 3.0,
            jitter_m=self.jitter_m, jitter_rad=np.radians(self.jitter_deg),
            sensor=SensorModel(float(self.sigma_hit_m), float(self.sigma_range), float(self.z_rand), int(self.free_checks),
                               float(self.echo_offset_m)),
            temper=float(self.temper), ess_threshold=float(self.ess_threshold), prune_nats=float(self.prune_nats),
            alpha_slow=float(self.alpha_slow), alpha_fast=float(self.alpha_fast),
            uniform_heading=self.initial_heading == "uniform", heading_bound=np.radians(self.start_heading_bound_deg),
        )

    def beliefs(self, X: Sequence[Firings]) -> list[Belief]:
        """The particles and evidence at the end of each run (:class:`~gslbench.methods.mcl.particle_filter.Belief`)."""
        from gslbench.methods.mcl.particle_filter import localize

        settings = self.settings()
        # one generator per run: a set's result does not depend on the batch it came in
        return [localize(run, self.field_, self.free_, settings, self.run_rng(i)) for i, run in enumerate(_firings(X))]

    def run_rng(self, i: int) -> np.random.Generator:
        """The generator of the batch's run ``i`` (from ``random_state``)."""
        return np.random.default_rng([np.random.SeedSequence(self.random_state).entropy, i])

    def evidence(self, X: Sequence[Firings]) -> np.ndarray:
        """Each room's tempered log evidence per echo at the end of each run, shape (n_sets, n_classes)."""
        out = np.zeros((len(X), len(self.classes_)))
        for i, belief in enumerate(self.beliefs(X)):
            score = belief.log_evidence[self.classes_] / max(1, belief.n_echoes)
            out[i] = np.where(np.isfinite(score), score, NO_ROOM_SCORE)
        return out

    def decision_function(self, X: Sequence[Firings]) -> np.ndarray:
        """Each room's evidence per echo (:meth:`evidence`), shape (n_sets, n_classes); higher =
        likelier, and comparable from run to run (a low maximum: an unknown room)."""
        return self.evidence(X)

    def predict(self, X: Sequence[Firings]) -> np.ndarray:
        """The room with the most evidence at the end of each run."""
        return self.classes_[np.argmax(self.evidence(X), axis=1)]


def _firings(X: Any) -> list[Firings]:
    if isinstance(X, (list, tuple)) and all(isinstance(x, Firings) for x in X):
        return list(X)
    raise InputError("X: expected the output of MCLClassifier.prepare (a list of Firings); call prepare(runs) first")
