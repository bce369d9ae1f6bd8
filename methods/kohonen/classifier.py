"""The method the paper compares against: Kohonen self-organizing maps per room ([23], §5.1).

The predecessor paper (Janét et al., "Global Self-Localization for Autonomous Mobile Robots
Using Self-Organizing Kohonen Neural Networks", IROS 1995, reference [23]) is not available. This
module reads it from what the paper says of it (§4.3, §5.1):

- one Kohonen self-organizing map (a 2-D mesh of nodes with 2-D weights) per room, trained with
  MiniSom on the pooled sonar points of that room's training sets, after gross shifting;
- recall assigns a test set to the room whose map fits its points best: the lowest mean, over
  the set's points, of the distance to the nearest node;
- three preprocessing steps: *gross shifting* (§4.3, shared with every method), *fine
  shifting* ("recall several times on sampled and incrementally shifted sonar data until a best
  fit between the Kohonen mesh and sonar data is found", §5.1) and *dormant node pruning*
  (nodes that win too few training points after training are removed before recall: fewer
  than ``min_win_share`` times a node's mean share of its room's points, so that the threshold
  means the same whatever the number of training sets).

Fine shifting is the slow step of the paper; :mod:`gslbench.methods.kohonen.fine_shift` does it exactly (the same
shift and score as a brute-force loop) but fast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from gslbench.datasets.errors import InputError
from gslbench.methods.base import CloudMethod, Synapses
from gslbench.methods.constraints import RANDOM_STATE, Boolean, Integer, ListOf, Options, Real
from gslbench.methods.search_space import Choice, FloatRange, IntRange
from gslbench.methods.shortlist import DESCRIPTOR_SIZE, RoomIndex, run_descriptor, shortlist_size

INITS = ("pca", "random")

#: Most candidate translations per rotation (a 201 x 201 lattice); beyond, the search is a bad idea.
MAX_SHIFTS = 201 * 201


@dataclass(frozen=True)
class FineShifted:
    """Test clouds with their best fit to every room's map (what ``prepare_fitted`` returns).

    Attributes
    ----------
    clouds : list of ndarray of shape (n_i, 2)
        The gross-shifted clouds, as ``prepare`` returned them.
    shifts : ndarray of shape (n_sets, n_rooms, 2)
        The chosen translation of each cloud for each room's map (metres; zero without fine
        shifting).
    rotations_deg : ndarray of shape (n_sets, n_rooms)
        The chosen rotation about the cloud's centroid, applied before the translation
        (degrees; zero unless rotations are tried).
    shortlisted : ndarray of shape (n_sets, n_rooms), bool, or None
        The rooms each cloud was fine-shifted against (``shortlist``); None: every room.
    scores : ndarray of shape (n_sets, n_rooms) or None
        The search's best score of each cloud for each room (``inf`` where none was searched),
        bit for bit the score that recall computes for that move, so that recall need not
        compute it again; None: not kept (no fine shifting).
    maps : list of ndarray or None
        The estimator's ``nodes_`` that ``scores`` were searched on: recall uses the scores only
        when its own ``nodes_`` is that very list (a refit or another estimator has another).
    """

    clouds: list[np.ndarray]
    shifts: np.ndarray
    rotations_deg: np.ndarray
    shortlisted: np.ndarray | None = None
    scores: np.ndarray | None = None
    maps: list[np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self.clouds)


class KohonenClassifier(CloudMethod):
    """One self-organizing map per room; recall by best fit, with fine shifting and pruning (§5.1).

    The phases (:mod:`gslbench.methods.base`) divide the work so that fine shifting is timed as
    preprocessing, as the paper counts it (§5.1):

    - ``prepare(runs)``: the gross-shifted clouds (a list of arrays of shape (n_i, 2)), like
      every :class:`~gslbench.methods.base.CloudMethod`, fitted or not;
    - ``fit(clouds, y)``: one map per room, and the fine-shift lookup tables (the fine-shift
      parameters in force at ``fit`` are the ones recall uses);
    - ``prepare_fitted(clouds)``: fine shifting, the search for each cloud's best rotation and
      translation against each room's map, returned as a :class:`FineShifted` (zero moves
      without fine shifting);
    - ``predict`` / ``decision_function``: recall, the mean distance of each moved cloud's
      points to each room's nearest node, and the best room. Given plain clouds they fine-shift
      them first, so ``clone``, ``cross_val_score`` and ``GridSearchCV`` work on clouds.

    Parameters
    ----------
    map_shape : (int, int)
        Rows and columns of each room's map. [23] does not give its size, sigma or schedule;
        the defaults (8 x 8, sigma 1, 10 000 iterations) were chosen on a separate tuning
        dataset (seed 99), not on the benchmark's seeds: larger maps or sigma fitted worse,
        fewer iterations clearly worse, more no better.
    sigma : float
        Initial neighbourhood radius, in map units (MiniSom's asymptotic decay).
    learning_rate : float
        Initial learning rate (MiniSom's asymptotic decay).
    iterations : int
        Weight updates per room's map, one random training point each (MiniSom's ``train``
        with ``random_order``; about 1 s per 40 000 updates, 10 maps of 10 000 about 2.5 s).
    init : {"pca", "random"}
        "pca": nodes start on a regular mesh spanning the room's two principal axes, one
        standard deviation each way ("the Kohonen nodes are easily initialized to increments
        scaled to the data set size", §5.1); "random": nodes start on random training points.
    fine_shift : bool
        Search small moves of each test cloud for the best fit to each room's map (§5.1).
    shift_range_m : float
        Largest translation tried along each axis, metres.
    shift_step_m : float
        Translation lattice step, metres (translations ``-n step .. n step``, n = floor(range / step)).
    shift_rotations_deg : tuple of float
        Rotations about the cloud's centroid tried besides none (degrees); empty: none.
    prune_dormant : bool
        Remove the nodes that win too few training points (§5.1; see ``min_win_share``).
    min_win_share : float
        A node survives pruning when it wins at least this share of its map's mean wins per node
        (the room's training points / nodes); 0 keeps every node. Relative, so that it means the
        same at any number of training sets. 0.75 was chosen on the tuning seeds 90-92 by
        validation accuracy (``benchmark/configs/tuning/kohonen.toml``, ``reports/tuning/kohonen``):
        the largest share in 0.01-1.0 whose validation accuracy (95.83 %) is not below the
        unpruned map's (94.17 %); it prunes about 27 % of the nodes (1.0 prunes half and scores
        88.33 %). The differences up to 0.75 are one or two validation sets: within noise.
        The former ``min_wins = 1`` (an absolute count) pruned no node on any seed.
    shortlist : int
        Rooms fine-shifted and scored per test set: the ``shortlist`` likeliest by a cheap
        rotation-invariant descriptor (:mod:`gslbench.methods.shortlist`); the others score
        ``inf``. 0 (default: the paper's method, unchanged), or at least the number of rooms,
        visits every room. Not the paper's (issue 15): an option for many rooms; with it,
        ``fit`` also builds one lookup table per room, so that a shortlisted room's search is
        the same exact search on its own table.
    random_state : int, RandomState or None
        Seeds each room's map (initialisation and the order of training points).

    Attributes
    ----------
    classes_ : ndarray of shape (n_rooms,)
    weights_ : ndarray of shape (n_rooms, rows * cols, 2)
        Every trained node, metres, in the gross-shifted frame.
    wins_ : ndarray of shape (n_rooms, rows * cols), int64
        Training points each node wins (is nearest to).
    min_wins_ : ndarray of shape (n_rooms,)
        Each room's pruning threshold in training points (``min_win_share`` x mean wins per node).
    nodes_ : list of ndarray of shape (n_nodes_r, 2)
        The nodes used at recall (all of them, or those surviving pruning).
    table_ : gslbench.methods.kohonen.fine_shift_table.DistanceTable or None
        Distance lookup tables of the fine-shift search (built in ``fit``; None without it).
    room_tables_ : list of DistanceTable or None
        One table per room, for the shortlisted search (None unless ``fine_shift`` and a
        ``shortlist`` smaller than the number of rooms).
    index_ : gslbench.methods.shortlist.RoomIndex
        The training clouds' descriptors, by room, for the shortlist.
    """

    #: switches that leave the maps' training draws alone (recall-time search, pruning after
    #: training): variants differing only in them share a random_state, so they are paired
    paired_params = ("fine_shift", "shift_range_m", "shift_step_m", "shift_rotations_deg", "prune_dormant", "min_win_share",
                     "shortlist")
    parameter_constraints = {
        "map_shape": [ListOf(Integer(1), length=2, names=("rows", "cols"))],
        "sigma": [Real(0, closed="neither")],
        "learning_rate": [Real(0, closed="neither")],
        "iterations": [Integer(1)],
        "init": [Options(*INITS)],
        "fine_shift": [Boolean()],
        "shift_range_m": [Real(0)],
        "shift_step_m": [Real(0, closed="neither")],
        "shift_rotations_deg": [ListOf(Real(-180, 180))],
        "prune_dormant": [Boolean()],
        "min_win_share": [Real(0)],
        "shortlist": [Integer(0)],
        "random_state": [*RANDOM_STATE],
    }
    #: what a tuning study searches (issue 26), the fine shift's rotations included
    search_space = {
        "map_shape": Choice((6, 6), (8, 8), (10, 10), (12, 12)),
        "sigma": FloatRange(0.5, 3.0),
        "learning_rate": FloatRange(0.1, 1.0),
        "iterations": IntRange(2000, 20000, log=True),
        "shift_range_m": FloatRange(0.25, 1.0),
        "shift_rotations_deg": Choice((), (-10.0, 10.0), (-20.0, -10.0, 10.0, 20.0), (-30.0, -15.0, 15.0, 30.0)),
        "min_win_share": FloatRange(0.0, 1.0),
    }
    runtime_imports = ("minisom", "scipy.spatial", "gslbench.methods.kohonen.fine_shift",
                       "gslbench.methods.kohonen.fine_shift_table", "gslbench.methods.kohonen.nearest_node")

    def __init__(
        self,
        map_shape: tuple[int, int] = (8, 8),
        sigma: float = 1.0,
        learning_rate: float = 0.5,
        iterations: int = 10000,
        init: str = "pca",
        fine_shift: bool = True,
        shift_range_m: float = 0.5,
        shift_step_m: float = 0.05,
        shift_rotations_deg: tuple[float, ...] = (),
        prune_dormant: bool = True,
        min_win_share: float = 0.75,
        shortlist: int = 0,
        random_state: int | np.random.RandomState | None = 0,
    ) -> None:
        self.map_shape = map_shape
        self.sigma = sigma
        self.learning_rate = learning_rate
        self.iterations = iterations
        self.init = init
        self.fine_shift = fine_shift
        self.shift_range_m = shift_range_m
        self.shift_step_m = shift_step_m
        self.shift_rotations_deg = shift_rotations_deg
        self.prune_dormant = prune_dormant
        self.min_win_share = min_win_share
        self.shortlist = shortlist
        self.random_state = random_state

    # ------------------------------------------------------------------ validation
    def check_params(self) -> None:
        """Raise InputError if these params cannot run (the table, then the shift lattice's size)."""
        self._checked_params()

    def _checked_params(self) -> tuple[tuple[int, int], np.ndarray, np.ndarray]:
        """Map shape, candidate shifts and rotations from the params; InputError if invalid."""
        from gslbench.methods.kohonen.fine_shift import candidate_rotations, candidate_shifts

        super().check_params()
        shifts = candidate_shifts(float(self.shift_range_m), float(self.shift_step_m))
        if len(shifts) > MAX_SHIFTS:
            raise InputError(
                f"shift_range_m / shift_step_m = {self.shift_range_m!r} / {self.shift_step_m!r}: gives {len(shifts)} "
                f"translations, more than {MAX_SHIFTS}; use a larger step or a smaller range"
            )
        return (int(self.map_shape[0]), int(self.map_shape[1])), shifts, candidate_rotations(self.shift_rotations_deg)

    # ------------------------------------------------------------------ phases
    def fit(self, X: Sequence[np.ndarray], y: np.ndarray) -> "KohonenClassifier":
        """Train one map per room on the pooled points of its training sets.

        Parameters
        ----------
        X : list of ndarray of shape (n_i, 2)
            Gross-shifted training clouds (``prepare(runs)``).
        y : ndarray of shape (n_sets,)
            Room label of each set.
        """
        from sklearn.utils import check_random_state

        from gslbench.methods.kohonen.fine_shift import shift_offsets
        from gslbench.methods.kohonen.fine_shift_table import DistanceTable

        map_shape, shifts, rotations = self._checked_params()
        clouds = _clouds(X)
        y = np.asarray(y)
        if y.shape != (len(clouds),):
            raise InputError(f"y of shape {y.shape}: must hold one label per training set ({len(clouds)})")
        self.classes_ = np.unique(y)
        rng = check_random_state(self.random_state)
        seeds = rng.randint(0, 2**31 - 1, size=len(self.classes_))
        weights, wins = [], []
        for label, seed in zip(self.classes_, seeds):
            points = np.concatenate([c for c, lab in zip(clouds, y) if lab == label])
            if len(points) == 0:
                raise InputError(f"room {label!r}: its training sets hold no sonar points; a map needs at least one")
            w = self._train_map(points, map_shape, int(seed))
            weights.append(w)
            wins.append(np.bincount(_nearest(points, w), minlength=len(w)))
        self.weights_ = np.stack(weights)
        self.wins_ = np.stack(wins)
        mean_wins = self.wins_.sum(axis=1, keepdims=True) / self.wins_.shape[1]
        self.min_wins_ = self.min_win_share * mean_wins[:, 0]
        keep = self.wins_ >= self.min_wins_[:, None] if self.prune_dormant else np.ones_like(self.wins_, dtype=bool)
        for label, k, w, m in zip(self.classes_, keep, self.wins_, self.min_wins_):
            if not k.any():
                raise InputError(f"min_win_share = {self.min_win_share}: would prune every node of room {label!r} "
                                 f"(its busiest node wins {w.max()} training points, the threshold is {m:.1f}); "
                                 "lower min_win_share")
        self.nodes_ = [w[k] for w, k in zip(self.weights_, keep)]
        self.shifts_, self.rotations_ = shifts, rotations
        self.table_ = self.room_tables_ = None
        if self.fine_shift:
            all_points = np.concatenate(clouds)
            n_steps = len(shift_offsets(float(self.shift_range_m), float(self.shift_step_m))) // 2
            extent = tuple(np.maximum(all_points.max(axis=0), 0.0))
            self.table_ = DistanceTable.build(self.nodes_, n_steps, float(self.shift_step_m), extent)
            if self._n_visited() < len(self.nodes_):
                self.room_tables_ = [DistanceTable.build([n], n_steps, float(self.shift_step_m), extent) for n in self.nodes_]
        self.index_ = RoomIndex.build(clouds, np.searchsorted(self.classes_, y), len(self.classes_))
        return self

    def _n_visited(self) -> int:
        """Rooms fine-shifted and scored per set (all of them unless ``shortlist`` is smaller)."""
        return shortlist_size(int(self.shortlist), len(self.classes_))

    def _shortlist_indices(self, clouds: list[np.ndarray]) -> np.ndarray | None:
        """Room indices visited per set, likeliest first, shape (n_sets, k); None: every room."""
        k = self._n_visited()
        if k == len(self.classes_):
            return None
        return self.index_.shortlist(np.array([run_descriptor(c) for c in clouds]).reshape(-1, DESCRIPTOR_SIZE), k)

    def shortlists(self, X: Sequence[np.ndarray] | FineShifted) -> np.ndarray:
        """The rooms each set is fine-shifted and scored against, shape (n_sets, k), labels.

        Likeliest first; every room in label order when ``shortlist`` is 0 or at least the
        number of rooms. The harness reads it for recall@k; recall never sees labels.
        """
        self._check_fitted()
        clouds = X.clouds if isinstance(X, FineShifted) else _clouds(X)
        rooms = self._shortlist_indices(clouds)
        if rooms is None:
            return np.broadcast_to(self.classes_, (len(clouds), len(self.classes_))).copy()
        return self.classes_[rooms]

    def _train_map(self, points: np.ndarray, map_shape: tuple[int, int], seed: int) -> np.ndarray:
        """A trained map's nodes, shape (rows * cols, 2), metres.

        MiniSom trains on the points centred and divided by one isotropic scale (so that its
        PCA initialisation spans one standard deviation of the room, and Euclidean geometry is
        kept); the weights are mapped back to metres.
        """
        from minisom import MiniSom

        from gslbench.methods.kohonen.som_training import train_som

        centre = points.mean(axis=0)
        scale = math.sqrt(float(points.var(axis=0).mean())) or 1.0
        z = (points - centre) / scale
        som = MiniSom(*map_shape, 2, sigma=float(self.sigma), learning_rate=float(self.learning_rate), random_seed=seed)
        if self.init == "pca" and len(points) > 1:
            som.pca_weights_init(z)
        else:
            som.random_weights_init(z)
        train_som(som, z, int(self.iterations))  # som.train(z, iterations, random_order=True), compiled: the same weights
        return som.get_weights().reshape(-1, 2) * scale + centre

    def prepare_fitted(self, X: Sequence[np.ndarray] | FineShifted) -> FineShifted:
        """Fine shifting (§5.1, preprocessing): each cloud's best move for each room's map.

        The search is exact: the same rotation, translation and score as a brute-force loop
        over every candidate (:mod:`gslbench.methods.kohonen.fine_shift`). Without fine
        shifting every move is zero. An empty cloud keeps zero moves.
        """
        from gslbench.methods.kohonen.fine_shift import fine_shift_search

        if isinstance(X, FineShifted):
            return X
        self._check_fitted()
        clouds = _clouds(X)
        n_rooms = len(self.nodes_)
        shifts = np.zeros((len(clouds), n_rooms, 2))
        rotations = np.zeros((len(clouds), n_rooms))
        rooms = self._shortlist_indices(clouds)
        shortlisted = None
        if rooms is not None:
            shortlisted = np.zeros((len(clouds), n_rooms), dtype=bool)
            np.put_along_axis(shortlisted, rooms, True, axis=1)
        if self.table_ is not None:
            best = np.full((len(clouds), n_rooms), np.inf)
            for i, cloud in enumerate(clouds):
                if not len(cloud):
                    continue
                if rooms is None:
                    found = fine_shift_search(cloud, self.nodes_, self.table_, self.shifts_, self.rotations_)
                    shifts[i] = self.shifts_[found.index % len(self.shifts_)]
                    rotations[i] = self.rotations_[found.index // len(self.shifts_)]
                    best[i] = found.scores
                    continue
                if self.room_tables_ is None:
                    raise InputError(f"shortlist = {self.shortlist}: this estimator was fitted without it; fit again with it set")
                for r in rooms[i]:
                    found = fine_shift_search(cloud, [self.nodes_[r]], self.room_tables_[r], self.shifts_, self.rotations_)
                    shifts[i, r] = self.shifts_[found.index[0] % len(self.shifts_)]
                    rotations[i, r] = self.rotations_[found.index[0] // len(self.shifts_)]
                    best[i, r] = found.scores[0]
            return FineShifted(clouds=clouds, shifts=shifts, rotations_deg=rotations, shortlisted=shortlisted, scores=best,
                               maps=self.nodes_)
        return FineShifted(clouds=clouds, shifts=shifts, rotations_deg=rotations, shortlisted=shortlisted)

    def scores(self, X: Sequence[np.ndarray] | FineShifted) -> np.ndarray:
        """Recall: the mean distance (metres) from each moved cloud's points to each room's nearest node.

        Returns
        -------
        ndarray of shape (n_sets, n_rooms)
            Columns follow ``classes_``; an empty cloud scores ``inf`` everywhere, and so does a
            room off a cloud's shortlist. With fine shifting, each score is the fine-shift
            search's best score, bit for bit (kept by ``prepare_fitted`` for these maps, so
            not computed again).
        """
        from gslbench.methods.kohonen.fine_shift import rotate_about_centroid
        from gslbench.methods.kohonen.nearest_node import compiled_score

        moved = self.prepare_fitted(X)
        if moved.shifts.shape[1:] != (len(self.nodes_), 2):
            raise InputError(f"X holds moves for {moved.shifts.shape[1]} rooms, this estimator knows {len(self.nodes_)}; "
                             "prepare X with this fitted estimator")
        if moved.scores is not None and moved.maps is self.nodes_:
            return moved.scores.copy()
        out = np.full((len(moved), len(self.nodes_)), np.inf)
        for i, cloud in enumerate(moved.clouds):
            if len(cloud) == 0:
                continue
            for r, nodes in enumerate(self.nodes_):
                if moved.shortlisted is not None and not moved.shortlisted[i, r]:
                    continue
                angle, shift = float(moved.rotations_deg[i, r]), moved.shifts[i, r]
                points = cloud if self.table_ is None else rotate_about_centroid(cloud, angle) + shift
                out[i, r] = compiled_score(points, nodes)
        return out

    def decision_function(self, X: Sequence[np.ndarray] | FineShifted) -> np.ndarray:
        """Room scores of shape (n_sets, n_rooms): minus the best-fit mean distance (higher = better)."""
        return -self.scores(X)

    def predict(self, X: Sequence[np.ndarray] | FineShifted) -> np.ndarray:
        """The room whose map fits each set best (lowest score; the first room on ties)."""
        best = np.argmin(self.scores(X), axis=1)
        return self.classes_[best]

    def _check_fitted(self) -> None:
        if not hasattr(self, "nodes_"):
            raise InputError("KohonenClassifier is not fitted; call fit(clouds, labels) first")

    def synapses(self) -> Synapses:
        """Two weights per surviving node, per room's map (no biases)."""
        layers = {f"map {label}": {"connections": 2 * len(n), "free_parameters": 2 * len(n)}
                  for label, n in zip(self.classes_, self.nodes_)}
        total = sum(layer["connections"] for layer in layers.values())
        pruned = 2 * int(self.weights_.shape[0] * self.weights_.shape[1]) - total  # two weights per pruned node
        return Synapses(connections=total, free_parameters=total, layers=layers, pruned_connections=pruned)


def _nearest(points: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Index of the nearest node of each point."""
    from scipy.spatial import cKDTree

    return cKDTree(nodes).query(points)[1]


def _clouds(X: Any) -> list[np.ndarray]:
    """Validated clouds: a list of finite float64 arrays of shape (n_i, 2)."""
    if isinstance(X, np.ndarray) and X.dtype != object:
        raise InputError(f"X is an array of shape {X.shape}: must be a list of clouds of shape (n_i, 2), e.g. from prepare(runs)")
    clouds = []
    for i, c in enumerate(X):
        a = np.asarray(c, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 2:
            raise InputError(f"X[{i}] of shape {a.shape}: each cloud must have shape (n_points, 2)")
        if not np.isfinite(a).all():
            raise InputError(f"X[{i}] holds NaN or infinite coordinates; clouds must be finite")
        clouds.append(a)
    if not clouds:
        raise InputError("X is empty: give at least one cloud")
    return clouds


