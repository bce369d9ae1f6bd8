"""Beyond the paper: localisation that survives dead-reckoning drift, by map matching.

The paper's characters are mapped from dead reckoning (§2.2), so every turn's heading error
rotates the rest of the run (§2.2.2); at its largest test corruption the paper's methods lose
most of their accuracy to that. :class:`DriftMatchClassifier` matches each run against maps
learned from the training runs, searching the run's rotation as well as its translation:

- **maps, no floor plans**: each room's map is a likelihood field (:mod:`gslbench.methods.drift.fields`)
  of its own 16 training runs, registered to one another by the same alignment as at recall
  (run 0 placed by gross shifting, §4.3, then every run aligned to the growing map; then every
  run realigned to the map of all, ``map_passes`` times);
- **recall**: a test run is placed in every room's map -- a global search over rotations
  (default +-45 degrees; 180 for any heading) and all translations (:mod:`gslbench.methods.drift.global_search`),
  then a local rigid refinement (shifts, rotations, finer shifts: fine shifting over rotations,
  §5.1, against maps instead of Kohonen meshes); the room whose map gives the placed run the
  highest mean log-likelihood per point wins;
- **per-leg chain** (``leg_correction=True``, off by default): after the rigid placement, the
  heading of every turn is corrected in order, each correction rotating the rest of the run
  about that turn's pivot (:mod:`gslbench.methods.drift.legs`). It undoes drift, but it also lets a
  wrong room's map bend a run into shape; on the tuning seeds' validation runs it gains
  nothing over the rigid placement (``reports/tuning/drift``), so it is an option.

**Phases** (:mod:`gslbench.methods.base`): ``prepare`` splits each run into its legs (the same
for a fitted or an unfitted estimator); the search of every run against every room's map is
*recall*, done in ``predict`` / ``decision_function``, not preprocessing. That is our reading:
the paper counts the Kohonen method's fine shifting as preprocessing (§5.1) because it only
moves the data before recall, whereas here the search and the score are one computation (the
best placement's likelihood is the room's score), so it is timed as prediction.

It uses only what the robot knows (mapped points and dead-reckoned poses, in order) and the
assumption that it turns in place and then drives straight (§2.2.2). Options switch each idea
on or off for a study (the drift-ideas config, never run, is in the history:
``git show 24f4bf2:benchmark/configs/drift_ideas.toml``): ``rotation_range_deg=0`` is
translation-only fine shifting, ``map_passes=0`` pools the gross-shifted training runs
unregistered, ``leg_correction=True`` adds the per-leg chain (in the maps' registration too).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from gslbench.datasets.characters import gross_shift
from gslbench.datasets.dataset import Run
from gslbench.datasets.errors import InputError
from gslbench.methods.base import Method
from gslbench.methods.constraints import Boolean, Integer, Real
from gslbench.methods.search_space import Choice, FloatRange, IntRange
from gslbench.methods.drift.legs import Legs, apply_transforms, split_legs, thin_legs
from gslbench.methods.shortlist import DESCRIPTOR_SIZE, RoomIndex, run_descriptor, shortlist_size

#: points of a run used by the rigid refinement of its global placements
REFINE_POINTS = 200
#: rooms fully aligned per test set by default (issue 27): every room up to 20 rooms (exhaustive), the
#: 20 likeliest above; k = 20 chosen on tuning seeds at the test corruption (reports/tuning/shortlist_test_corruption)
DEFAULT_SHORTLIST = 20


@dataclass(frozen=True)
class _Maps:
    """Fine and coarse fields of every room (``fields.Field``, ``global_search.CoarseBank``, ``global_search.CoarsePyramids``)."""

    fine: list[Any]
    coarse: Any
    pyramids: Any

    def __post_init__(self) -> None:
        from gslbench.methods.drift.placement import PackedFields

        object.__setattr__(self, "_packed", PackedFields.pack(self.fine))  # with the maps, so that recall never builds it

    def packed(self) -> Any:
        """The fine fields packed for the compiled kernel (``placement.PackedFields``), built with the maps."""
        return self.__dict__["_packed"]


class DriftMatchClassifier(Method):
    """Drift-robust global self-localisation by map matching (module docstring).

    By default one rigid placement per room; ``leg_correction=True`` adds the per-leg chain.

    Parameters
    ----------
    cell_m : float
        Lattice spacing of the fine maps, metres.
    bandwidth_m : float
        Gaussian kernel of the fine maps, metres.
    coarse_cell_m, coarse_bandwidth_m : float
        The same for the coarse maps of the global search.
    outlier_weight : float
        Share of points expected off the map, in (0, 1).
    rotation_range_deg : float
        Global rotations searched: ``[-range, range]`` (180: any heading, full rotation
        invariance; 0: translation only).
    rotation_step_deg : float
        Step of the global rotation search.
    candidates : int
        Global placements refined per room.
    leg_correction : bool
        Correct the heading of every turn (the per-leg chain); False: one rigid placement.
    max_turn_error_deg : float
        Largest heading correction tried per turn.
    turn_step_deg : float
        Step of the per-turn corrections.
    turn_prior_deg : float
        Standard deviation of the Gaussian prior on a turn's heading error (its penalty is
        ``delta**2 / (2 sigma**2)`` nats against the points' log-likelihood).
    window_legs : int
        Legs whose points decide each turn's correction (with ``leg_correction``). 8 and
        ``leg_correction=False`` were chosen on the tuning seeds 90-92 by validation accuracy
        (``benchmark/configs/tuning/drift.toml``, ``reports/tuning/drift``): rigid placement and
        the chain with 8 legs both scored 100 %, windows of 4 and 2 legs 98.3 and 97.5 %; the
        tie goes to the rigid placement, cheaper by 45 % of the recall time.
    max_points : int
        Points per run used for alignment and scoring (every k-th point of each leg).
    map_passes : int
        Passes realigning every training run to the map of all (0: training runs pooled after
        gross shifting, unregistered).
    map_margin_m : float
        Map lattice kept around the training points, metres.
    shortlist : int
        Rooms fully aligned per test set: the ``shortlist`` likeliest by a cheap
        rotation-invariant descriptor (:mod:`gslbench.methods.shortlist`); 0, or at least the
        number of rooms, aligns every room (exhaustive). Not the paper's (issue 15). The
        default, 20 (``DEFAULT_SHORTLIST``, issue 27), engages by itself: exhaustive up to 20
        rooms, the 20 likeliest above. It was chosen at the study's test corruption on tuning
        seeds 90-92 (``benchmark/configs/tuning/shortlist_test_corruption.toml``,
        ``reports/tuning/shortlist_test_corruption``: the 235 pooled rooms, 1,410 held-out
        runs; rule: the smallest k whose recall@k is at least 99 %: recall@20 99.65 %). An
        earlier choice at the training corruption, k = 10 (``reports/tuning/shortlist``), kept
        only 92.5 % of the true rooms at the test corruption. At up to 20 rooms (the paper's
        ten included) every room is aligned, so those results are the exhaustive search's.

    Attributes
    ----------
    classes_ : ndarray of shape (n_rooms,)
    maps_ : _Maps
        Every room's fine fields and the coarse bank.
    radius_ : float
        Half-side of the square binned around a run's centroid in the global search, metres:
        the farthest a training point lies from its run's centroid, rounded up to a coarse cell
        (chosen on the training runs; it was a fixed 11 m set from the built-in rooms' sizes).
    index_ : gslbench.methods.shortlist.RoomIndex
        The training runs' descriptors, by room, for the shortlist.
    """

    def __init__(
        self,
        cell_m: float = 0.05,
        bandwidth_m: float = 0.15,
        coarse_cell_m: float = 0.5,
        coarse_bandwidth_m: float = 0.5,
        outlier_weight: float = 0.2,
        rotation_range_deg: float = 45.0,
        rotation_step_deg: float = 5.0,
        candidates: int = 3,
        leg_correction: bool = False,
        max_turn_error_deg: float = 30.0,
        turn_step_deg: float = 1.0,
        turn_prior_deg: float = 10.0,
        window_legs: int = 8,
        max_points: int = 600,
        map_passes: int = 2,
        map_margin_m: float = 1.0,
        shortlist: int = DEFAULT_SHORTLIST,
    ) -> None:
        self.cell_m = cell_m
        self.bandwidth_m = bandwidth_m
        self.coarse_cell_m = coarse_cell_m
        self.coarse_bandwidth_m = coarse_bandwidth_m
        self.outlier_weight = outlier_weight
        self.rotation_range_deg = rotation_range_deg
        self.rotation_step_deg = rotation_step_deg
        self.candidates = candidates
        self.leg_correction = leg_correction
        self.max_turn_error_deg = max_turn_error_deg
        self.turn_step_deg = turn_step_deg
        self.turn_prior_deg = turn_prior_deg
        self.window_legs = window_legs
        self.max_points = max_points
        self.map_passes = map_passes
        self.map_margin_m = map_margin_m
        self.shortlist = shortlist

    _POSITIVE = [Real(0, closed="neither")]
    _NON_NEGATIVE = [Real(0)]
    parameter_constraints = {
        "cell_m": _POSITIVE, "bandwidth_m": _POSITIVE, "coarse_cell_m": _POSITIVE, "coarse_bandwidth_m": _POSITIVE,
        "outlier_weight": [Real(0, 1, closed="neither")],
        "rotation_range_deg": _NON_NEGATIVE, "rotation_step_deg": _POSITIVE,
        "candidates": [Integer(1)],
        "leg_correction": [Boolean()],
        "max_turn_error_deg": _NON_NEGATIVE, "turn_step_deg": _POSITIVE, "turn_prior_deg": _POSITIVE,
        "window_legs": [Integer(1)], "max_points": [Integer(1)], "map_passes": [Integer(0)],
        "map_margin_m": _NON_NEGATIVE, "shortlist": [Integer(0)],
    }
    #: what a tuning study searches (issue 26): the maps, the global search and the chain;
    #: grids and steps of the search (``cell_m``, ``coarse_*``, ``turn_step_deg``) set the cost,
    #: not the model, and ``shortlist`` is a recall-time switch (``reports/tuning/shortlist``)
    search_space = {
        "bandwidth_m": FloatRange(0.05, 0.4, log=True),
        "outlier_weight": FloatRange(0.05, 0.5),
        "rotation_range_deg": FloatRange(15.0, 90.0),
        "candidates": IntRange(1, 8),
        "leg_correction": Choice(False, True),
        "window_legs": IntRange(2, 12),
        "max_points": IntRange(200, 1200, log=True),
        "map_passes": IntRange(0, 3),
    }
    # the numerical modules are imported when first needed, so that ``gslbench methods`` stays fast
    runtime_imports = ("gslbench.methods.drift.fields", "gslbench.methods.drift.global_search")

    # ------------------------------------------------------------------ phases
    def prepare(self, runs: Sequence[Run]) -> list[Legs]:
        """The legs of every run (turn in place, then drive straight, §2.2.2), fitted or not."""
        return [split_legs(run) for run in runs]

    def fit(self, X: Sequence[Legs], y: np.ndarray) -> "DriftMatchClassifier":
        """Build every room's map from its training runs, registered to one another."""
        self.check_params()
        self._fit_maps(_legs(X), np.asarray(y))
        return self

    def _fit_maps(self, legs: list[Legs], y: np.ndarray) -> list[list[np.ndarray]]:
        """Set ``classes_``, ``radius_`` and ``maps_``; return each room's registered training runs."""
        from gslbench.methods.drift.global_search import CoarseBank

        if len(legs) != len(y) or len(legs) == 0:
            raise InputError(f"fit: {len(legs)} training sets and {len(y)} labels; give one label per set, at least one set")
        self.classes_ = np.unique(y)
        self.radius_ = _search_radius(legs, self.coarse_cell_m)
        from gslbench.methods.drift.global_search import CoarsePyramids

        fine, coarse, registered = [], [], []
        for label in self.classes_:
            registered.append(self._register([leg for leg, lab in zip(legs, y) if lab == label]))
            points = np.vstack(registered[-1])
            fine.append(self._field(points, coarse=False))
            coarse.append(self._field(points, coarse=True))
        self.maps_ = _Maps(fine, CoarseBank.from_fields(coarse, self._radius()), CoarsePyramids.from_fields(coarse, self._radius()))
        self.index_ = RoomIndex.build([leg.points for leg in legs], np.searchsorted(self.classes_, y), len(self.classes_))
        return registered

    def shortlists(self, X: Sequence[Legs]) -> np.ndarray:
        """The rooms each set is fully aligned against, likeliest first, shape (n_sets, k), labels.

        ``k`` is ``shortlist`` (the number of rooms when it is 0 or larger). The harness reads it
        for recall@k (the share of sets whose true room is on the list); recall never sees labels.
        """
        self._check_fitted()
        return self.classes_[self._shortlist_indices(_legs(X))]

    def decision_function(self, X: Sequence[Legs]) -> np.ndarray:
        """Recall: mean log-likelihood per point of each set under each room, shape (n_sets, n_rooms)."""
        self._check_fitted()
        return self._recall(_legs(X))

    def predict(self, X: Sequence[Legs]) -> np.ndarray:
        """The room of each set: the map under which its aligned points are likeliest."""
        return self.classes_[np.argmax(self.decision_function(X), axis=1)]

    # ------------------------------------------------------------------ internals
    def _check_fitted(self) -> None:
        if not hasattr(self, "maps_"):
            raise InputError("DriftMatchClassifier is not fitted; call fit(prepare(runs), labels) first")

    def _shortlist_indices(self, legs: list[Legs]) -> np.ndarray:
        """Room indices aligned per set, shape (n_sets, k): the likeliest first, or all rooms in order."""
        n_rooms = len(self.classes_)
        k = shortlist_size(int(self.shortlist), n_rooms)
        if k == n_rooms:
            return np.broadcast_to(np.arange(n_rooms), (len(legs), n_rooms)).copy()
        return self.index_.shortlist(np.array([run_descriptor(run.points) for run in legs]).reshape(-1, DESCRIPTOR_SIZE), k)

    def _radius(self) -> float:
        return self.radius_

    def _field(self, points: np.ndarray, coarse: bool) -> Any:
        from gslbench.methods.drift.fields import build_field

        cell, bw = (self.coarse_cell_m, self.coarse_bandwidth_m) if coarse else (self.cell_m, self.bandwidth_m)
        return build_field(points, cell, bw, self.outlier_weight, self.map_margin_m)

    def _register(self, runs: list[Legs]) -> list[np.ndarray]:
        """Registered points of each of one room's training runs (module docstring)."""
        placed = [gross_shift(runs[0].points)]
        if self.map_passes == 0:
            return [gross_shift(r.points) for r in runs]
        for run in runs[1:]:
            maps = self._maps_of(np.vstack(placed))
            placed.append(self._align(run, maps)[0][1])
        for _ in range(self.map_passes - 1):
            maps = self._maps_of(np.vstack(placed))
            placed = [self._align(run, maps)[0][1] for run in runs]
        return placed

    def _maps_of(self, points: np.ndarray) -> _Maps:
        from gslbench.methods.drift.global_search import CoarseBank, CoarsePyramids

        coarse = [self._field(points, coarse=True)]
        return _Maps([self._field(points, coarse=False)], CoarseBank.from_fields(coarse, self._radius()),
                     CoarsePyramids.from_fields(coarse, self._radius()))

    def _angles(self) -> np.ndarray:
        """Global rotations searched, radians (a full turn when the range reaches 180 degrees)."""
        if self.rotation_range_deg >= 180.0:
            return np.radians(np.arange(-180.0, 180.0 - 1e-9, self.rotation_step_deg))
        n = int(np.floor(self.rotation_range_deg / self.rotation_step_deg + 1e-9))
        return np.radians(self.rotation_step_deg * np.arange(-n, n + 1))

    def _align(self, full: Legs, maps: _Maps) -> list[tuple[float, np.ndarray]]:
        """Per room: (sum of field values of all the aligned points, the aligned points) (:meth:`_place`)."""
        scores, transforms = self._place(full, maps)
        if len(full.points) == 0:
            return [(0.0, full.points.copy()) for _ in maps.fine]
        return [(float(score), apply_transforms(full, t)) for score, t in zip(scores, transforms)]

    def _place(self, full: Legs, maps: _Maps, rooms: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Per room of ``rooms`` (indices into ``maps``; default all): the sum of field values of all the aligned points, and its transform per leg.

        The placement is searched with at most ``max_points`` points of the run, then scored
        with all of them: the global candidates (:func:`gslbench.methods.drift.global_search.pyramid_candidates`),
        then per room and candidate the rigid refinement (shifts, rotations, finer shifts), the
        per-leg chain with ``leg_correction`` and the score, in one compiled call
        (:func:`gslbench.methods.drift.placement.place_rooms`).
        """
        from gslbench.methods.drift.global_search import pyramid_candidates
        from gslbench.methods.drift.placement import place_rooms

        visited = np.arange(len(maps.fine), dtype=np.int64) if rooms is None else np.asarray(rooms, dtype=np.int64)
        if len(full.points) == 0:
            return np.zeros(len(visited)), np.zeros((len(visited), full.n_legs, 3))
        legs = thin_legs(full, self.max_points)
        cands = pyramid_candidates(legs.points, maps.coarse, maps.pyramids, visited, self._angles(), self.candidates)
        coarse_pts = legs.points[:: max(1, len(legs.points) // REFINE_POINTS)]
        deltas = np.radians(np.arange(-self.max_turn_error_deg, self.max_turn_error_deg + 1e-9, self.turn_step_deg))
        prior = 0.5 / np.radians(self.turn_prior_deg) ** 2
        packed = maps.packed()
        scores, transforms = place_rooms(
            cands, visited, packed.values, packed.offsets, packed.shapes, packed.geometry,
            *_columns(coarse_pts), *_columns(legs.points), legs.starts, np.ascontiguousarray(legs.pivots, dtype=np.float64),
            *_columns(full.points), full.starts, self._stages(maps.coarse.cell), bool(self.leg_correction), deltas,
            float(prior), int(self.window_legs),
        )
        return scores, transforms

    def _stages(self, reach: float) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """The rigid refinement's stages of a global placement: shifts, rotations, finer shifts."""
        return (
            (np.zeros(1), np.array(_square(reach, reach / 4))),
            (np.radians(np.arange(-self.rotation_step_deg / 2, self.rotation_step_deg / 2 + 1e-9, 1.0)), np.zeros((1, 2))),
            (np.zeros(1), np.array(_square(reach / 4, self.cell_m))),
        )

    def _recall(self, legs: list[Legs]) -> np.ndarray:
        """Scores of every set under every room; rooms off a set's shortlist score -inf."""
        scores = np.full((len(legs), len(self.classes_)), -np.inf)
        rooms = self._shortlist_indices(legs)
        exhaustive = rooms.shape[1] == len(self.classes_)
        for i, run in enumerate(legs):
            n = max(len(run.points), 1)
            visited = np.arange(len(self.classes_)) if exhaustive else rooms[i]
            placed, _ = self._place(run, self.maps_, None if exhaustive else visited)
            for r, score in zip(visited, placed):
                scores[i, r] = score / n + self.maps_.fine[r].floor
        return scores


@functools.lru_cache(maxsize=64)
def _square(reach: float, step: float) -> np.ndarray:
    """Shifts of a square lattice ``-reach .. reach`` with the given step, shape (k, 2), read-only.

    Cached: the refinement asks for the same few lattices for every candidate of every room.
    """
    grid = step * np.arange(-np.floor(reach / step + 1e-9), np.floor(reach / step + 1e-9) + 1)
    out = np.array(np.meshgrid(grid, grid)).reshape(2, -1).T.copy()
    out.flags.writeable = False
    return out


def _columns(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The x and y columns of points, contiguous float64."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])


def _legs(X: Any) -> list[Legs]:
    if isinstance(X, (list, tuple)) and all(isinstance(x, Legs) for x in X):
        return list(X)
    raise InputError("X: expected the output of DriftMatchClassifier.prepare (a list of Legs); call prepare(runs) first")


def _search_radius(runs: Sequence[Legs], cell: float) -> float:
    """Half-side of the square binned around a run's centroid in the global search, metres.

    Chosen from the training runs, not from the rooms' sizes: the farthest any training point
    lies from its run's centroid (so no rotation pushes a training point out), rounded up to a
    whole coarse cell. A test run's points beyond it are outliers the maps never saw.
    """
    far = max((float(np.hypot(*(r.points - r.points.mean(axis=0)).T).max()) for r in runs if len(r.points)), default=cell)
    return float(np.ceil(far / cell) * cell)
