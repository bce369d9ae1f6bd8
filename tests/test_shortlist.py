"""The shortlist stage (``gslbench.methods.shortlist``): descriptor, index, recall@k, and its use by driftmatch and the Kohonen."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist, pdist

from gslbench.methods.drift.classifier import DEFAULT_SHORTLIST, DriftMatchClassifier
from gslbench.methods.kohonen.classifier import KohonenClassifier
from gslbench.methods.shortlist import (
    PAIR_EDGES, PAIR_POINTS, RING_EDGES, RoomIndex, run_descriptor, shortlist_recall, shortlist_size,
)
from gslbench.methods.tiny_rooms import tiny_rooms


def oracle_descriptor(points: np.ndarray) -> np.ndarray:
    """Independent oracle: counts by explicit comparison, pair distances by scipy's ``pdist``."""
    centroid = points.sum(axis=0) / len(points)
    ring = np.linalg.norm(points - centroid, axis=1)
    stride = int(np.ceil(len(points) / PAIR_POINTS))
    pairs = pdist(points[::stride])
    return np.concatenate([[np.count_nonzero(ring <= e) / len(ring) for e in RING_EDGES],
                           [np.count_nonzero(pairs <= e) / len(pairs) for e in PAIR_EDGES]])


@pytest.mark.parametrize("n_points", [40, 700])  # 700: the pair part thins the run
def test_descriptor_matches_the_oracle_under_any_rotation_and_translation(n_points):
    rng = np.random.default_rng(n_points)
    points = rng.uniform([0, 0], [9, 6], (n_points, 2))
    expected = oracle_descriptor(points)
    assert np.array_equal(run_descriptor(points), expected)
    for angle, shift in [(0.7, (3.0, -2.0)), (np.pi, (0.0, 0.0)), (-2.1, (-40.0, 17.5))]:
        c, s = np.cos(angle), np.sin(angle)
        moved = points @ np.array([[c, s], [-s, c]]) + shift
        assert np.allclose(run_descriptor(moved), expected, atol=1.5 / n_points)
        assert np.allclose(oracle_descriptor(moved), expected, atol=1.5 / n_points)


def test_descriptor_tells_a_long_room_from_a_square_one():
    rng = np.random.default_rng(0)
    square, long = rng.uniform([0, 0], [6, 6], (300, 2)), rng.uniform([0, 0], [14, 2.5], (300, 2))
    assert np.abs(run_descriptor(square) - run_descriptor(long)).max() > 0.2
    assert not run_descriptor(np.zeros((0, 2))).any()


def test_room_index_ranks_rooms_by_their_nearest_training_run():
    # descriptors on a line: room 0 at 0 and 10, room 1 at 3, room 2 at 6
    desc = np.zeros((4, 2))
    desc[:, 0] = [0.0, 10.0, 3.0, 6.0]
    index = RoomIndex(desc, np.array([0, 0, 1, 2]), 3)
    query = np.array([[9.0, 0.0], [3.5, 0.0], [4.5, 0.0]])
    every = cdist(query, desc)
    expected = np.column_stack([every[:, :2].min(axis=1), every[:, 2], every[:, 3]])
    assert np.allclose(index.room_distances(query), expected)
    assert np.allclose(expected, [[1, 6, 3], [3.5, 0.5, 2.5], [4.5, 1.5, 1.5]])
    assert index.shortlist(query, 2).tolist() == [[0, 2], [1, 2], [1, 2]]  # the 1.5 tie goes to the lower room
    assert index.shortlist(query, 9).shape == (3, 3)


def test_recall_at_k_on_a_tiny_case():
    lists = np.array([[0, 1], [2, 0], [1, 2], [2, 1]])
    assert shortlist_recall(lists, np.array([1, 1, 2, 0])) == 0.5
    assert shortlist_recall(lists, np.array([1, 1, -1, -1])) == 0.5  # withheld sets left out
    assert shortlist_recall(lists, np.array([-1, -1, -1, -1])) is None
    with pytest.raises(ValueError):
        shortlist_recall(lists, np.array([1, 1]))
    assert shortlist_size(0, 10) == 10 and shortlist_size(20, 10) == 10 and shortlist_size(3, 10) == 3


@pytest.fixture(scope="module")
def tiny():
    return tiny_rooms()


def test_driftmatch_shortlist_of_all_rooms_is_the_exhaustive_search(tiny):
    train, y, test, y_test = tiny
    n_rooms = len(np.unique(y))
    assert n_rooms <= DEFAULT_SHORTLIST  # the default aligns every room of a small set
    exhaustive = DriftMatchClassifier(shortlist=0)
    Xt = exhaustive.prepare(test)
    reference = exhaustive.fit(exhaustive.prepare(train), y).decision_function(Xt)
    for k in (n_rooms, DEFAULT_SHORTLIST):  # the shortlist is a recall-time switch: the same fitted maps
        model = exhaustive.set_params(shortlist=k)
        assert np.array_equal(model.decision_function(Xt), reference)
        assert model.shortlists(Xt).shape == (len(test), n_rooms)
    # a shorter list: its rooms score exactly as in the exhaustive search, the others -inf
    short = exhaustive.set_params(shortlist=n_rooms - 1)
    scores, lists = short.decision_function(Xt), short.shortlists(Xt)
    on = np.zeros_like(scores, dtype=bool)
    np.put_along_axis(on, np.searchsorted(short.classes_, lists), True, axis=1)
    assert lists.shape == (len(test), n_rooms - 1) and on.sum(axis=1).tolist() == [n_rooms - 1] * len(test)
    assert np.array_equal(scores[on], reference[on]) and np.all(np.isneginf(scores[~on]))
    assert shortlist_recall(lists, y_test) == np.mean([t in row for t, row in zip(y_test, lists)])


def test_the_default_shortlist_engages_above_its_length_by_itself():
    """Each of 24 training runs its own class: the default aligns 20 of them, each as the exhaustive search does."""
    train, _, test, _ = tiny_rooms(train_per_room=8)
    y = np.arange(len(train))
    model = DriftMatchClassifier(map_passes=0)
    assert len(y) > DEFAULT_SHORTLIST == model.get_params()["shortlist"]
    X = model.prepare(test)
    model.fit(model.prepare(train), y)
    scores, lists = model.decision_function(X), model.shortlists(X)
    reference = model.set_params(shortlist=0).decision_function(X)
    assert lists.shape == (len(test), DEFAULT_SHORTLIST)
    assert np.isfinite(scores).sum(axis=1).tolist() == [DEFAULT_SHORTLIST] * len(test)
    on = np.isfinite(scores)
    assert np.array_equal(scores[on], reference[on])


def test_kohonen_shortlist_scores_its_rooms_as_the_exhaustive_search(tiny):
    train, y, test, _ = tiny
    n_rooms = len(np.unique(y))
    params = {"iterations": 500}
    full = KohonenClassifier(**params)
    X, Xt = full.prepare(train), full.prepare(test)
    reference = full.fit(X, y).scores(Xt)
    same = KohonenClassifier(shortlist=n_rooms, **params).fit(X, y)
    assert same.room_tables_ is None and np.array_equal(same.scores(Xt), reference)
    short = KohonenClassifier(shortlist=1, **params).fit(X, y)
    scores, lists = short.scores(short.prepare_fitted(Xt)), short.shortlists(Xt)
    rows = np.arange(len(test))
    picked = np.searchsorted(short.classes_, lists[:, 0])
    assert np.array_equal(scores[rows, picked], reference[rows, picked])
    assert np.isinf(scores).sum() == len(test) * (n_rooms - 1)
    assert np.array_equal(short.predict(Xt), lists[:, 0])
