"""``tour_plan``: the tour filter handed the floor plan, its room graph and its geometry (issue 23).

The floor-plan regime's counterpart of :mod:`gslbench.methods.tour`: it declares ``knows =
{"floor_plan"}``, so the harness hands ``fit`` the building's
:class:`~gslbench.datasets.floor_plan.OccupancyMap`, and the reports rank it with the methods that
know the plan (``mcl``), never with those that do not. Everything a ``tour`` learns from the
training tours it takes from the plan instead; the base, its emissions and their calibration are
``tour``'s.

* **Which room a drive came from**: ``B(a | b) = 1 / |R(b)|`` for the rooms ``a`` with a route
  into ``b`` (the plan's :attr:`~gslbench.datasets.floor_plan.OccupancyMap.routes`: the rule the
  tours are drawn by, :mod:`gslbench.datasets.buildings.tours`), with :data:`PLAN_DOUBT` of the
  probability spread over the other rooms, so that a plan that misses a door cannot rule out the
  truth. A plan without routes (a room set: no doors) gives no graph: ``B`` as ``tour`` learns it.
* **How far** (``drive = "anchors"``, ``geometry = "plan"``): each room's anchor position is read
  off the plan (:func:`plan_anchors`: the ``anchor_percentile`` of the x and of the y of its wall
  cells, the surfaces next to its floor that its echoes come from), so every pair of rooms has an
  expected vector ``p_b - p_a``, driven in training or not; the spread is pooled over the training
  drives' residuals against it (at least ``min_drive_sigma_m``; no training drive: that minimum).
  ``geometry = "learned"`` keeps ``tour``'s least-squares anchors (the ablation: the graph alone).
  The other drive features keep ``tour``'s learned means.

It is a variant, not an oracle of the answer: the plan's walls stand in for the echoes' anchor
(a room's 5th-percentile echo is not exactly its 5th-percentile wall cell), and the drives'
odometry and the base's scores are the robot's. ``tests/test_tour_plan.py`` checks that it reaches
the answer where the plan decides it (two identical rooms told apart by the plan's graph alone,
and by its geometry alone, with no training tour at all).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from scipy import ndimage

from gslbench.datasets.errors import InputError
from gslbench.datasets.floor_plan import OccupancyMap, check_floor_plan
from gslbench.methods.constraints import Options
from gslbench.methods.tour import TourClassifier, TourSets

#: the share of ``B(. | b)`` the plan leaves to the rooms without a route into ``b`` (design: the
#: tours follow the plan's routes; a small share keeps a plan that misses a door from ruling out the truth)
PLAN_DOUBT = 1e-6
#: where a room's anchor comes from (module docstring)
GEOMETRIES = ("plan", "learned")


def plan_anchors(plan: OccupancyMap, rooms: np.ndarray, percentile: float) -> np.ndarray:
    """Each room's anchor in the plan's frame: the ``percentile`` of its wall cells' x and of their y.

    A room's wall cells are the plan's surface cells next to (8-connected) its floor; a room
    without any (a plan with no surfaces) is anchored on its floor cells. Cell centres, metres.

    Parameters
    ----------
    plan : OccupancyMap
    rooms : ndarray of shape (n_rooms,), int
        Room indices into ``plan.rooms``, each with floor in ``plan.room``.
    percentile : float
        As ``tour``'s ``anchor_percentile``.

    Returns
    -------
    ndarray of shape (n_rooms, 2)
    """
    out = np.empty((len(rooms), 2))
    boxes = ndimage.find_objects(plan.room + 1)
    for i, r in enumerate(np.asarray(rooms, dtype=np.int64)):
        box = boxes[r] if 0 <= r < len(boxes) else None
        if box is None:
            raise InputError(f"floor plan: room {r} ({plan.rooms[r] if 0 <= r < len(plan.rooms) else '?'}) has no floor cell")
        rows = slice(max(box[0].start - 1, 0), box[0].stop + 1)
        cols = slice(max(box[1].start - 1, 0), box[1].stop + 1)
        floor = plan.room[rows, cols] == r
        walls = ndimage.binary_dilation(floor, structure=np.ones((3, 3), dtype=bool)) & plan.surface[rows, cols]
        row, col = np.nonzero(walls if walls.any() else floor)
        x = plan.origin[0] + (cols.start + col + 0.5) * plan.resolution
        y = plan.origin[1] + (rows.start + row + 0.5) * plan.resolution
        out[i] = np.percentile(x, percentile), np.percentile(y, percentile)
    return out


class TourPlanClassifier(TourClassifier):
    """``tour`` with the floor plan's room graph and geometry (module docstring).

    Parameters
    ----------
    geometry : {"plan", "learned"}
        Where the rooms' anchor positions come from (``drive = "anchors"``).
    **others
        As :class:`~gslbench.methods.tour.TourClassifier`.

    Attributes
    ----------
    As :class:`~gslbench.methods.tour.TourClassifier`'s; ``log_before_`` from the plan's routes
    (when it has them), ``room_position_`` from the plan (``geometry = "plan"``).
    """

    knows: ClassVar[frozenset[str]] = frozenset({"floor_plan"})
    parameter_constraints = {**TourClassifier.parameter_constraints, "geometry": [Options(*GEOMETRIES)]}
    paired_params = (*TourClassifier.paired_params, "geometry")

    def __init__(self, base: str = "driftmatch", base_params: dict | None = None, drive: str = "anchors",
                 anchor_percentile: float = 5.0, drift_correction: bool = True, folds: int = 4, calibration_per_room: int = 4,
                 emission_floor: float = 1e-3, transition_prior: float = 0.1, min_drive_sigma_m: float = 0.25,
                 move_outlier_weight: float = 0.1, geometry: str = "plan", random_state: int | np.random.RandomState | None = 0):
        super().__init__(base=base, base_params=base_params, drive=drive, anchor_percentile=anchor_percentile,
                         drift_correction=drift_correction, folds=folds, calibration_per_room=calibration_per_room,
                         emission_floor=emission_floor, transition_prior=transition_prior, min_drive_sigma_m=min_drive_sigma_m,
                         move_outlier_weight=move_outlier_weight, random_state=random_state)
        self.geometry = geometry

    def fit(self, X: TourSets, y: np.ndarray, floor_plan: OccupancyMap | None = None) -> "TourPlanClassifier":
        """Fit as ``tour``, then take the room graph and geometry from the plan.

        Parameters
        ----------
        X : TourSets
            ``prepare`` of the training sets.
        y : ndarray of shape (n_sets,)
            Room labels, indices into ``floor_plan.rooms``.
        floor_plan : OccupancyMap
            The building's plan (the harness hands it to a method that knows it).
        """
        y = np.asarray(y)
        floor_plan = check_floor_plan("tour_plan", floor_plan, y)
        super().fit(X, y)
        pairs, _, moves = self._training_drives(X, y)
        if floor_plan.routes is not None:
            self.log_before_ = self._plan_transitions(floor_plan.routes)
        if self.drive == "anchors" and self.geometry == "plan":
            self._plan_geometry(plan_anchors(floor_plan, self.classes_, float(self.anchor_percentile)), pairs, moves)
        return self

    def _plan_transitions(self, routes: frozenset[tuple[int, int]]) -> np.ndarray:
        """``log B(a | b)``, shape (n_rooms, n_rooms): uniform over the rooms with a route into ``b``."""
        n = len(self.classes_)
        into = np.array([[(int(a), int(b)) in routes for b in self.classes_] for a in self.classes_])
        k = into.sum(axis=0, keepdims=True)
        share = np.where(into, (1.0 - PLAN_DOUBT) / np.maximum(k, 1), PLAN_DOUBT / np.maximum(n - k, 1))
        share = np.where((k == 0) | (k == n), 1.0 / n, share)  # no route in (or every room): no say
        return np.log(share)

    def _plan_geometry(self, positions: np.ndarray, pairs: list[tuple[int, int]], moves: list[Any]) -> None:
        """The plan's anchor positions, every pair comparable; the spread from the training drives."""
        n = len(self.classes_)
        self.room_position_ = positions
        self.room_group_ = np.zeros(n, dtype=np.int64)
        self.expected_move_ = positions[None, :, :] - positions[:, None, :]
        self.same_group_ = np.ones((n, n), dtype=bool)
        if pairs:
            a, b = np.array(pairs, dtype=np.int64).T
            residuals = np.array(moves, dtype=np.float64).reshape(-1, 2) - (positions[b] - positions[a])
            spread = float(np.sqrt(np.mean(np.square(residuals))))
        else:
            spread = 0.0
        self.drive_sigma_ = max(spread, self.min_drive_sigma_m)
