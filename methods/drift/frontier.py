"""Beyond the paper, round two (issue 17): driftmatch for a lost robot in a changing building.

:class:`FrontierMatchClassifier` is :class:`~gslbench.methods.drift.classifier.DriftMatchClassifier`
with other defaults and one more idea, each an option:

- **any start heading at today's cost**: a full turn of global rotations (``rotation_range_deg
  = 180``) searched at a coarser step; the local refinement already searches +-half a step at 1
  degree, so the coarse step costs little accuracy and the full turn costs about as much as
  driftmatch's +-45 degrees at 5 degrees;
- **per-leg turn corrections with a prior** (``leg_correction``, ``turn_prior_deg``,
  ``max_turn_error_deg``): driftmatch's per-leg chain, its prior matched to a corruption level;
- **a calibrated open-set score** (``calibration``): each room's score of a run is compared with
  the scores its own training runs get, leave-one-run-out, from maps built without them
  (``"shift"``: minus their mean; ``"zscore"``: and divided by their standard deviation). Only
  training runs are used; a wrong room's map gives a stranger's run a score far below what that
  room's own runs get, even where the raw likelihood is high (a lookalike room).

The defaults were chosen on tuning seeds 90-91 (``benchmark/configs/tuning_frontier.toml``,
``reports/tuning/frontier``); see the class docstring.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from gslbench.methods.constraints import Options
from gslbench.methods.drift.classifier import DriftMatchClassifier, _legs, _Maps
from gslbench.methods.drift.legs import Legs

#: smallest standard deviation of a room's leave-one-run-out scores (nats per point)
MIN_SPREAD = 1e-3


class FrontierMatchClassifier(DriftMatchClassifier):
    """driftmatch with a full-turn coarse heading search and a calibrated score (module docstring).

    Parameters
    ----------
    cell_m, bandwidth_m, coarse_cell_m, coarse_bandwidth_m, outlier_weight, rotation_range_deg,
    rotation_step_deg, candidates, leg_correction, max_turn_error_deg, turn_step_deg,
    turn_prior_deg, window_legs, max_points, map_passes, map_margin_m
        As :class:`~gslbench.methods.drift.classifier.DriftMatchClassifier`; the defaults that
        differ (``rotation_range_deg = 180``, ``rotation_step_deg = 15``) were chosen on tuning
        seeds 90-91 (``reports/tuning/frontier``).
    calibration : {"none", "shift", "zscore"}
        How each room's raw score (mean log-likelihood per point) is calibrated by the
        leave-one-run-out scores of that room's training runs.

    Attributes
    ----------
    calibration_ : ndarray of shape (n_rooms, 2)
        Per room, the mean and standard deviation of its training runs' leave-one-run-out
        scores (0 and 1 where not calibrated or where a room has fewer than two runs).
    """

    def __init__(
        self,
        cell_m: float = 0.05,
        bandwidth_m: float = 0.15,
        coarse_cell_m: float = 0.5,
        coarse_bandwidth_m: float = 0.5,
        outlier_weight: float = 0.2,
        rotation_range_deg: float = 180.0,
        rotation_step_deg: float = 15.0,
        candidates: int = 3,
        leg_correction: bool = False,
        max_turn_error_deg: float = 30.0,
        turn_step_deg: float = 1.0,
        turn_prior_deg: float = 10.0,
        window_legs: int = 8,
        max_points: int = 600,
        map_passes: int = 2,
        map_margin_m: float = 1.0,
        calibration: str = "zscore",
    ) -> None:
        super().__init__(
            cell_m=cell_m, bandwidth_m=bandwidth_m, coarse_cell_m=coarse_cell_m, coarse_bandwidth_m=coarse_bandwidth_m,
            outlier_weight=outlier_weight, rotation_range_deg=rotation_range_deg, rotation_step_deg=rotation_step_deg,
            candidates=candidates, leg_correction=leg_correction, max_turn_error_deg=max_turn_error_deg,
            turn_step_deg=turn_step_deg, turn_prior_deg=turn_prior_deg, window_legs=window_legs,
            max_points=max_points, map_passes=map_passes, map_margin_m=map_margin_m,
        )
        self.calibration = calibration

    parameter_constraints = {**DriftMatchClassifier.parameter_constraints, "calibration": [Options("none", "shift", "zscore")]}

    def fit(self, X: Sequence[Legs], y: np.ndarray) -> "FrontierMatchClassifier":
        """driftmatch's maps, then each room's leave-one-run-out score statistics (``calibration``)."""
        self.check_params()
        legs, y = _legs(X), np.asarray(y)
        registered = self._fit_maps(legs, y)
        self.calibration_ = np.tile([0.0, 1.0], (len(self.classes_), 1))
        if self.calibration != "none":
            for r, label in enumerate(self.classes_):
                own = [leg for leg, lab in zip(legs, y) if lab == label]
                self.calibration_[r] = self._held_out_statistics(own, registered[r])
            if self.calibration == "shift":
                self.calibration_[:, 1] = 1.0
        return self

    def decision_function(self, X: Sequence[Legs]) -> np.ndarray:
        """driftmatch's scores, calibrated per room: ``(score - mean) / spread``, shape (n_sets, n_rooms)."""
        raw = super().decision_function(X)
        return (raw - self.calibration_[:, 0]) / self.calibration_[:, 1]

    def _held_out_statistics(self, runs: list[Legs], registered: list[np.ndarray]) -> tuple[float, float]:
        """Mean and spread of the scores of a room's runs, each placed in the map of the others."""
        if len(runs) < 2:
            return 0.0, 1.0
        scores = [self._held_out_score(run, [p for j, p in enumerate(registered) if j != i]) for i, run in enumerate(runs)]
        spread = float(np.std(scores, ddof=1)) if len(scores) > 2 else 1.0
        return float(np.mean(scores)), max(spread, MIN_SPREAD)

    def _held_out_score(self, run: Legs, others: list[np.ndarray]) -> float:
        """The recall score of ``run`` (its own dead-reckoned legs) under the map of ``others``."""
        maps: _Maps = self._maps_of(np.vstack(others))
        score, _ = self._align(run, maps)[0]
        return score / max(len(run.points), 1) + maps.fine[0].floor
