"""``tour``: the room after a walk through several, from any scoring method and the odometry (issue 23).

A lost robot that drives on through a door and maps the next room has more to go on than one
room: the rooms it passed and the drives between them. ``tour`` wraps a *base* method that
scores rooms (``decision_function``, else ``predict_proba``) and filters over the rooms
(:mod:`gslbench.methods.tour_filter`); it never sees the floor plan, only the runs, the
dead-reckoned drives (:class:`~gslbench.datasets.dataset.Tour`) and, in training, the rooms of
the training tours.

**What it learns** (``fit``, on the training sets; each carries the drive into it from the
room before, :mod:`gslbench.datasets.buildings.tours`):

* the base, on the training sets, as the base alone would be;
* **emissions**: ``softmax(score / T)`` of the base's scores, mixed with ``emission_floor`` of a
  uniform (so that one bad room cannot rule out the truth), ``T`` chosen by cross-validation
  over the training sets as the unknown-room threshold is
  (:func:`gslbench.benchmark.harness.operating_point.fold_of`'s rule: run ``j`` of a room in fold
  ``j mod folds``; a fold model fitted on the other folds scores the held-out runs with
  ``j < calibration_per_room``; ``T`` minimizes their negative log-likelihood);
* **which room a drive came from**: ``B(a | b) = (N(a, b) + transition_prior) / (N(., b) +
  transition_prior * n_rooms)``, from the training tours' pairs (``N``: drives from ``a`` into
  ``b``), so pairs the training never drove get a small weight, never zero;
* **how far** (``drive``): ``"anchors"`` (the default) turns each drive into the vector between
  the two rooms' anchors (:func:`anchor_move`) and learns every room's anchor position by least
  squares over the training drives (``p_b - p_a = v``, per connected group of rooms), so that a
  pair never driven in training has an expected vector too; the likelihood is a normal around
  ``p_b - p_a`` with one spread pooled over the training residuals (at least
  ``min_drive_sigma_m``), mixed with ``move_outlier_weight`` of the normal of all training drives.
  ``"displacement"`` and ``"path_length"``: one number per drive (the straight-line dead-reckoned
  displacement, or the odometer's path length), a normal around the pair's training mean with one
  pooled spread; a pair never seen gets the normal of all training drives. ``"none"``: the room
  sequence only.

**Our reading of the frames** (``drift_correction``): each run starts in the frame the protocol
gives every run, north-up as the robot believes it at its start (the single-room methods'
characters rely on it too; ``start_heading_error_deg`` is its error). With ``drift_correction``
(the default) the drive's direction is taken in the next run's start frame: the heading the robot
believed at the end of the drive minus the heading it starts the next run with is the drift of
the run before and of the drive, and it is taken out. In this benchmark's data that start heading
is the true one within ``start_heading_error_deg``: the correction uses the per-run north the
protocol hands the robot. ``drift_correction = False`` (the ablation) turns the drive by the
believed end heading only, as a robot that keeps one heading belief through the tour would.

``predict`` gives the likeliest current room (the last of each tour); a set without a tour gets
the base's own prediction (``decision_function`` is then the calibrated base score, whose
argmax is the base's: tour_rooms = 1 reproduces the base, the tests check it).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import log_softmax, logsumexp
from scipy.stats import norm

from gslbench.datasets.dataset import Run
from gslbench.datasets.errors import InputError
from gslbench.datasets.source import index_in_class
from gslbench.methods.base import Method, load_method, method_parameters
from gslbench.methods.constraints import RANDOM_STATE, Boolean, InstanceOf, Integer, Options, Real
from gslbench.methods.search_space import FloatRange
from gslbench.methods.tour_filter import filter_rooms

#: the drive features (module docstring)
DRIVE_FEATURES = ("anchors", "displacement", "path_length", "none")
#: the temperature's search interval, log10
LOG10_T_RANGE = (-3.0, 3.0)


@dataclass(frozen=True)
class TourSets:
    """Prepared tours: the base's input for the current rooms, and for the earlier ones.

    Attributes
    ----------
    runs : list of Run
        Each set's own run (without its tour), for the cross-validated calibration.
    X : Any
        The base's ``prepare`` of ``runs``.
    X_earlier : Any or None
        The base's ``prepare`` of every test tour's earlier runs, flat (None: none; a training
        tour's earlier runs are not prepared: its rooms are told).
    offsets : ndarray of shape (n_sets + 1,), int64
        Set i's earlier runs are ``X_earlier[offsets[i]:offsets[i + 1]]``.
    drives : list of ndarray
        Each set's drives (shape (n_earlier, 4); (0, 4) without a tour).
    labels : list of ndarray or None
        Each set's told earlier rooms (training tours), else None.
    moves : list of ndarray
        ``drive = "anchors"``: each set's drives as anchor-to-anchor vectors (:func:`anchor_move`),
        shape (n_earlier, 2); else zeros of that shape (unused).
    """

    runs: list[Run]
    X: Any
    X_earlier: Any
    offsets: np.ndarray
    drives: list[np.ndarray]
    labels: list[np.ndarray | None]
    moves: list[np.ndarray]


def _finite_scores(scores: np.ndarray) -> np.ndarray:
    """Scores with each row's non-finite entries replaced: ``+inf`` (a certain room) by the row's
    top finite score plus 1e6, ``-inf`` or NaN (a room ruled out) by its lowest minus 1e6; a row
    without a finite score becomes uniform (all 0)."""
    s = np.asarray(scores, dtype=np.float64)
    finite = np.isfinite(s)
    out = np.zeros_like(s)
    rows = finite.any(axis=1)
    if rows.any():
        kept, ok = s[rows], finite[rows]
        top = np.nanmax(np.where(ok, kept, np.nan), axis=1, keepdims=True)
        low = np.nanmin(np.where(ok, kept, np.nan), axis=1, keepdims=True)
        out[rows] = np.where(ok, kept, np.where(kept == np.inf, top + 1e6, low - 1e6))
    return out


def anchor(run: Run, percentile: float) -> np.ndarray:
    """A run's anchor in its own dead-reckoned frame: the ``percentile`` of its mapped points'
    x and of their y (0: the south-west corner that gross shifting puts at the origin, §4.3)."""
    points = np.asarray(run.points, dtype=np.float64).reshape(-1, 2)
    if len(points) == 0:
        return np.zeros(2)
    return np.percentile(points, percentile, axis=0)


def anchor_move(before: Run, after: Run, drive: np.ndarray, percentile: float, drift_correction: bool = True) -> np.ndarray:
    """The drive from ``before`` into ``after`` as the vector between the two rooms' anchors.

    Each run's frame is north-up as the robot believes it at the run's start (the protocol's frame
    of a run, §2.2.2), so the vector ``anchor(after) - anchor(before)`` is about the same for every
    drive between the same two rooms, whichever runs: the end of ``before`` relative to its anchor,
    plus the drive turned north-up, plus the anchor of ``after`` relative to its start. With
    ``drift_correction`` the drive is turned by the heading the robot starts ``after`` with, minus
    the drive's believed heading change (module docstring, our reading of the frames); without, by
    the believed heading at the end of ``before``.
    """
    end = np.asarray(before.poses_dr[-1], dtype=np.float64)
    heading = float(after.poses_dr[0, 2]) - float(drive[2]) if drift_correction else float(end[2])
    c, s = np.cos(heading), np.sin(heading)
    leg = np.array([c * drive[0] - s * drive[1], s * drive[0] + c * drive[1]])
    return end[:2] - anchor(before, percentile) + leg + anchor(after, percentile) - np.asarray(after.poses_dr[0, :2], dtype=np.float64)


class TourClassifier(Method):
    """Localization over a tour of rooms: a base method's scores filtered with the odometry (module docstring).

    Parameters
    ----------
    base : str
        The registered method whose scores it filters (one without the floor plan).
    base_params : dict or None
        The base's own parameters (None: its defaults).
    drive : {"anchors", "displacement", "path_length", "none"}
        The drive feature (module docstring); ``"none"``: the room sequence only.
    anchor_percentile : float
        A room's anchor: this percentile of its mapped points' x and of their y (:func:`anchor`).
    drift_correction : bool
        Take the drive's direction in the next run's start frame (module docstring, our reading).
    folds : int
        Folds of the emission calibration.
    calibration_per_room : int
        Held-out training runs per room that calibrate the emissions.
    emission_floor : float
        Share of a uniform mixed into every emission.
    transition_prior : float
        Pseudo-count of every drive pair.
    min_drive_sigma_m : float
        Smallest spread of a pair's drive feature, metres.
    move_outlier_weight : float
        ``"anchors"``: the share of the normal of all training drives mixed into a pair's likelihood.
    random_state : int, RandomState or None
        Passed to the base when it takes one.

    Attributes
    ----------
    classes_ : ndarray of shape (n_rooms,)
    base_ : Method
        The base, fitted on every training set.
    temperature_ : float
        The emissions' temperature (1 when the training sets are too few to calibrate).
    log_before_ : ndarray of shape (n_rooms, n_rooms)
        ``log B(a | b)``.
    room_position_, room_group_ : ndarray of shape (n_rooms, 2) and (n_rooms,)
        ``"anchors"``: each room's anchor position and its connected group of rooms.
    expected_move_, same_group_ : ndarray of shape (n_rooms, n_rooms, 2) and (n_rooms, n_rooms)
        ``"anchors"``: ``p_b - p_a`` of each pair ``[a, b]``, and whether ``a`` and ``b`` share a group.
    drive_mean_ : ndarray of shape (n_rooms, n_rooms)
        ``"displacement"`` and ``"path_length"``: mean drive feature per pair (NaN: never driven in training).
    drive_sigma_ : float
        The pooled spread of a pair's drive feature (metres).
    drive_all_ : tuple
        Mean and spread of every training drive's feature.
    """

    parameter_constraints = {
        "base": [InstanceOf(str, "method name")],
        "base_params": [None, InstanceOf(dict, "table")],
        "drive": [Options(*DRIVE_FEATURES)],
        "anchor_percentile": [Real(0.0, 50.0)],
        "drift_correction": [Boolean()],
        "folds": [Integer(2, 10)],
        "calibration_per_room": [Integer(1, 100)],
        "emission_floor": [Real(0.0, 0.5, closed="neither")],
        "transition_prior": [Real(0.0, 10.0, closed="right")],
        "min_drive_sigma_m": [Real(0.0, 10.0, closed="right")],
        "move_outlier_weight": [Real(0.0, 1.0, closed="neither")],
        "random_state": [*RANDOM_STATE],
    }
    reads_tours = True
    #: what a tuning study searches (defaults inside; docs/reference/defaults.md)
    search_space = {
        "transition_prior": FloatRange(0.01, 2.0, log=True),
        "emission_floor": FloatRange(1e-4, 0.05, log=True),
        "min_drive_sigma_m": FloatRange(0.05, 2.0, log=True),
        "move_outlier_weight": FloatRange(0.01, 0.5, log=True),
    }
    #: switches that change no draw of the base's training: an ablation pairs them
    paired_params = ("drive", "anchor_percentile", "drift_correction", "emission_floor", "transition_prior", "min_drive_sigma_m", "move_outlier_weight")

    def __init__(self, base: str = "driftmatch", base_params: dict | None = None, drive: str = "anchors",
                 anchor_percentile: float = 5.0, drift_correction: bool = True, folds: int = 4, calibration_per_room: int = 4, emission_floor: float = 1e-3,
                 transition_prior: float = 0.1, min_drive_sigma_m: float = 0.25, move_outlier_weight: float = 0.1,
                 random_state: int | np.random.RandomState | None = 0):
        self.base = base
        self.base_params = base_params
        self.drive = drive
        self.anchor_percentile = anchor_percentile
        self.drift_correction = drift_correction
        self.folds = folds
        self.calibration_per_room = calibration_per_room
        self.emission_floor = emission_floor
        self.transition_prior = transition_prior
        self.min_drive_sigma_m = min_drive_sigma_m
        self.move_outlier_weight = move_outlier_weight
        self.random_state = random_state

    # ------------------------------------------------------------------ parameters
    def check_params(self) -> None:
        """The table, then: the base is a registered method that scores rooms and does not know the plan."""
        super().check_params()
        if self.base == "tour":
            raise InputError("base = 'tour': a tour cannot wrap itself; give a single-room method, e.g. \"driftmatch\"")
        try:
            cls = load_method(self.base)
        except KeyError as exc:
            raise InputError(f"base = {self.base!r}: {exc.args[0]}") from None
        if getattr(cls, "knows", frozenset()):
            raise InputError(f"base = {self.base!r}: knows {', '.join(sorted(cls.knows))}; tour never sees the floor plan, "
                             "give a method without it")
        if not (callable(getattr(cls, "decision_function", None)) or callable(getattr(cls, "predict_proba", None))):
            raise InputError(f"base = {self.base!r}: has neither decision_function nor predict_proba; tour filters scores")
        unknown = sorted(set(self.base_params or {}) - set(method_parameters(cls)))
        if unknown:
            raise InputError(f"base_params: {unknown[0]!r} is not a parameter of {self.base}; its parameters: "
                             f"{', '.join(method_parameters(cls))}")
        reason = cls.invalid_reason(self._base_params(cls))
        if reason:
            raise InputError(f"base_params: {reason}")

    @classmethod
    def seeded_as(cls, name: str, params: dict[str, Any]) -> tuple[str, dict[str, Any], tuple[str, ...]]:
        """The base's own seed identity: the harness gives a tour cell the ``random_state`` its base
        would get alone on the same data, which ``tour`` hands to the base (so that at
        ``tour_rooms = 1`` it predicts as the base's own cell)."""
        base = params.get("base", method_parameters(cls)["base"])
        try:
            base_cls = load_method(base)
        except KeyError:
            return super().seeded_as(name, params)
        return base_cls.seeded_as(base, dict(params.get("base_params") or {}))

    def _base_params(self, cls: type) -> dict[str, Any]:
        params = dict(self.base_params or {})
        if "random_state" in method_parameters(cls) and "random_state" not in params:
            params["random_state"] = self.random_state
        return params

    def _new_base(self) -> Method:
        cls = load_method(self.base)
        return cls(**self._base_params(cls))

    # ------------------------------------------------------------------ phases
    def prepare(self, runs: Sequence[Run]) -> TourSets:
        """The base's ``prepare`` of each set's own run, and of the test tours' earlier runs."""
        self.check_params()  # the base is built from the parameters
        base = self._new_base()
        own = [dataclasses.replace(r, tour=None) for r in runs]
        earlier: list[Run] = []
        offsets, drives, labels, moves = [0], [], [], []
        for run in runs:
            tour = run.tour
            if tour is not None and tour.labels is None:
                earlier.extend(tour.runs)
            offsets.append(len(earlier))
            drives.append(np.zeros((0, 4)) if tour is None else np.asarray(tour.drives, dtype=np.float64))
            labels.append(None if tour is None else tour.labels)
            if tour is not None and self.drive == "anchors":
                chain = [*tour.runs, run]
                moves.append(np.array([anchor_move(a, b, d, self.anchor_percentile, self.drift_correction)
                                       for a, b, d in zip(chain, chain[1:], drives[-1])]).reshape(-1, 2))
            else:  # no anchors to compute: one unused row per drive
                moves.append(np.zeros((len(drives[-1]), 2)))
        return TourSets(own, base.prepare(own), base.prepare(earlier) if earlier else None, np.array(offsets, dtype=np.int64),
                        drives, labels, moves)

    def fit(self, X: TourSets, y: np.ndarray) -> "TourClassifier":
        """Fit the base, calibrate its scores, learn the drives (module docstring)."""
        self.check_params()
        y = np.asarray(y)
        self.classes_ = np.unique(y)
        self.base_ = self._new_base()
        self.base_.fit(X.X, y)
        self.temperature_ = self._calibrate(X.runs, y)
        self._learn_drives(X, y)
        return self

    def prepare_fitted(self, X: TourSets) -> TourSets:
        """The base's ``prepare_fitted`` of both parts."""
        self._check_fitted()
        earlier = None if X.X_earlier is None else self.base_.prepare_fitted(X.X_earlier)
        return TourSets(X.runs, self.base_.prepare_fitted(X.X), earlier, X.offsets, X.drives, X.labels, X.moves)

    def decision_function(self, X: TourSets) -> np.ndarray:
        """Log posterior of the current room of each set, shape (n_sets, n_rooms)."""
        self._check_fitted()
        own = self._log_emissions(X.X)
        earlier = None if X.X_earlier is None else self._log_emissions(X.X_earlier)
        out = np.empty_like(own)
        for i in range(len(own)):
            a, b = X.offsets[i], X.offsets[i + 1]
            if b == a:
                out[i] = own[i] - logsumexp(own[i])
                continue
            emissions = np.vstack([earlier[a:b], own[i][None, :]])
            out[i] = filter_rooms(emissions, [self._log_moves(d, v) for d, v in zip(X.drives[i], X.moves[i])])[-1]
        return out

    def predict(self, X: TourSets) -> np.ndarray:
        """The likeliest current room of each set."""
        return self.classes_[np.argmax(self.decision_function(X), axis=1)]

    # ------------------------------------------------------------------ internals
    def _check_fitted(self) -> None:
        if not hasattr(self, "base_"):
            raise InputError("TourClassifier is not fitted; call fit(prepare(runs), labels) first")

    def _scores(self, base: Method, X: Any) -> np.ndarray:
        if callable(getattr(base, "decision_function", None)):
            return np.asarray(base.decision_function(X), dtype=np.float64)
        with np.errstate(divide="ignore"):
            return np.log(np.asarray(base.predict_proba(X), dtype=np.float64))

    def _log_emissions(self, X: Any, temperature: float | None = None, scores: np.ndarray | None = None) -> np.ndarray:
        s = self._scores(self.base_, X) if scores is None else scores
        t = self.temperature_ if temperature is None else temperature
        s = _finite_scores(s)
        log_p = log_softmax(s / t, axis=1)
        eps = self.emission_floor
        return np.logaddexp(np.log1p(-eps) + log_p, np.log(eps / s.shape[1]))

    def _calibrate(self, runs: list[Run], y: np.ndarray) -> float:
        """The temperature that makes the held-out training scores likeliest (module docstring)."""
        position = index_in_class(y)
        folds = min(self.folds, int(np.bincount(np.searchsorted(self.classes_, y)).min()))
        if folds < 2 or len(self.classes_) < 2:
            return 1.0
        fold = position % folds
        scores, truth = [], []
        for f in range(folds):
            held = np.flatnonzero((fold == f) & (position < self.calibration_per_room))
            if len(held) == 0:
                continue
            model = self._new_base()
            fitted = np.flatnonzero(fold != f)
            model.fit(model.prepare([runs[i] for i in fitted]), y[fitted])
            scores.append(self._scores(model, model.prepare_fitted(model.prepare([runs[i] for i in held]))))
            truth.append(np.searchsorted(self.classes_, y[held]))
        s, t = np.vstack(scores), np.concatenate(truth)

        def loss(log10_t: float) -> float:
            return -float(np.mean(self._log_emissions(None, 10.0**log10_t, s)[np.arange(len(t)), t]))

        return float(10.0 ** minimize_scalar(loss, bounds=LOG10_T_RANGE, method="bounded").x)

    def _feature(self, drive: np.ndarray) -> float:
        return float(np.hypot(drive[0], drive[1])) if self.drive == "displacement" else float(drive[3])

    def _training_drives(self, X: TourSets, y: np.ndarray) -> tuple[list[tuple[int, int]], list[np.ndarray], list[np.ndarray]]:
        """The drive into each training set that has one: its class pair ``(a, b)`` (indices into
        ``classes_``), the drive and its anchor move (a drive from a withheld room is left out)."""
        pairs: list[tuple[int, int]] = []
        drives_in: list[np.ndarray] = []
        moves_in: list[np.ndarray] = []
        for labels, drives, moves, b in zip(X.labels, X.drives, X.moves, np.searchsorted(self.classes_, y)):
            if labels is None or len(labels) == 0 or labels[-1] not in self.classes_:  # no tour, or from a withheld room
                continue
            pairs.append((int(np.searchsorted(self.classes_, labels[-1])), int(b)))  # counted once: the drive into this set
            drives_in.append(drives[-1])
            moves_in.append(moves[-1])
        return pairs, drives_in, moves_in

    def _learn_drives(self, X: TourSets, y: np.ndarray) -> None:
        n = len(self.classes_)
        pairs, drives, moves = self._training_drives(X, y)
        counts = np.zeros((n, n))
        for a, b in pairs:
            counts[a, b] += 1
        alpha = self.transition_prior
        self.log_before_ = np.log(counts + alpha) - np.log(counts.sum(axis=0, keepdims=True) + alpha * n)
        if self.drive == "anchors":
            self._learn_anchors(n, pairs, moves)
        elif self.drive != "none":
            self._learn_distances(n, pairs, [self._feature(drive) for drive in drives])

    def _learn_distances(self, n: int, pairs: list[tuple[int, int]], values: list[float]) -> None:
        """Per pair, the mean drive feature; one spread pooled over the pairs."""
        by_pair: dict[tuple[int, int], list[float]] = {}
        for pair, v in zip(pairs, values):
            by_pair.setdefault(pair, []).append(v)
        self.drive_mean_ = np.full((n, n), np.nan)
        residuals = []
        for (a, b), vs in by_pair.items():
            self.drive_mean_[a, b] = float(np.mean(vs))
            residuals.extend(np.asarray(vs) - self.drive_mean_[a, b])
        dof = len(residuals) - len(by_pair)  # one mean fitted per pair
        spread = float(np.sqrt(np.sum(np.square(residuals)) / dof)) if dof > 0 else 0.0
        self.drive_sigma_ = max(spread, self.min_drive_sigma_m)
        self.drive_all_ = (float(np.mean(values)), max(float(np.std(values)), self.min_drive_sigma_m)) if values else (0.0, 1.0)

    def _learn_anchors(self, n: int, pairs: list[tuple[int, int]], values: list[np.ndarray]) -> None:
        """Each room's anchor position, by least squares over the training drives (``p_b - p_a = v``),
        one per connected group of rooms (the first room of a group at the origin)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        a_idx = np.array([a for a, _ in pairs], dtype=np.int64)
        b_idx = np.array([b for _, b in pairs], dtype=np.int64)
        v = np.array(values, dtype=np.float64).reshape(-1, 2)
        links = coo_matrix((np.ones(len(pairs)), (a_idx, b_idx)), shape=(n, n))
        n_groups, group = connected_components(links, directed=False)
        self.room_group_ = group
        design = np.zeros((len(pairs) + n_groups, n))
        design[np.arange(len(pairs)), b_idx] += 1.0
        design[np.arange(len(pairs)), a_idx] -= 1.0
        for g in range(n_groups):  # pin the first room of each group at the origin
            design[len(pairs) + g, int(np.flatnonzero(group == g)[0])] = 1.0
        target = np.vstack([v, np.zeros((n_groups, 2))])
        self.room_position_ = np.linalg.lstsq(design, target, rcond=None)[0]
        self.expected_move_ = self.room_position_[None, :, :] - self.room_position_[:, None, :]  # [a, b] = p_b - p_a
        self.same_group_ = group[:, None] == group[None, :]
        residuals = v - (self.room_position_[b_idx] - self.room_position_[a_idx])
        dof = 2 * (len(pairs) - (n - n_groups))
        spread = float(np.sqrt(np.sum(np.square(residuals)) / dof)) if dof > 0 else 0.0
        self.drive_sigma_ = max(spread, self.min_drive_sigma_m)
        self.drive_all_ = ((v.mean(axis=0), max(float(v.std()), self.min_drive_sigma_m)) if len(v)
                           else (np.zeros(2), 1.0))

    def _log_moves(self, drive: np.ndarray, move: np.ndarray) -> np.ndarray:
        """``log M[a, b]`` of one drive: where it came from, and how far (module docstring)."""
        if self.drive == "none":
            return self.log_before_
        if self.drive == "anchors":
            seen = norm.logpdf(move, self.expected_move_, self.drive_sigma_).sum(axis=2)
            mean, spread = self.drive_all_
            unseen = float(norm.logpdf(move, mean, spread).sum())
            w = self.move_outlier_weight  # a drive the anchors explain badly (drift) stays possible
            return self.log_before_ + np.where(self.same_group_, np.logaddexp(np.log1p(-w) + seen, np.log(w) + unseen), unseen)
        f = self._feature(drive)
        seen = norm.logpdf(f, self.drive_mean_, self.drive_sigma_)
        unseen = float(norm.logpdf(f, *self.drive_all_))
        return self.log_before_ + np.where(np.isnan(self.drive_mean_), unseen, seen)
