"""The Kohonen baseline (``gslbench.methods.kohonen.classifier``): pruning, the declared phases, learning, sklearn behaviour."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.model_selection import cross_val_score

from gslbench.datasets.errors import InputError
from gslbench.methods.base import load_method
from gslbench.methods.kohonen.classifier import FineShifted, KohonenClassifier
from gslbench.methods.kohonen.fine_shift import fine_shift_search, nearest_node_score, rotate_about_centroid

FAST = dict(map_shape=(5, 5), iterations=400)


def blob_rooms(n_per_room=4, seed=0):
    """Two 'rooms' made of two far-apart point clusters each: a mesh spanning them leaves nodes in between."""
    rng = np.random.default_rng(seed)
    centres = [np.array([[0.5, 0.5], [4.5, 0.5]]), np.array([[0.5, 0.5], [0.5, 3.5]])]
    clouds, labels = [], []
    for room, cs in enumerate(centres):
        for _ in range(n_per_room):
            pts = cs[rng.integers(2, size=120)] + rng.normal(0, 0.15, (120, 2))
            clouds.append(pts - pts.min(axis=0))
            labels.append(room)
    return clouds, np.array(labels)


@pytest.fixture(scope="module")
def small(small_dataset):
    d = small_dataset
    km = KohonenClassifier()
    train_clouds, test_clouds = km.prepare(d.runs("train")), km.prepare(d.runs("test"))
    return train_clouds, d.labels[d.indices("train")], test_clouds, d.labels[d.indices("test")], d.runs("test")


# ---------------------------------------------------------------------- dormant node pruning (§5.1)
@pytest.mark.parametrize("share", [0.3, 1.0])
def test_pruning_removes_exactly_the_nodes_winning_too_few_points(share):
    clouds, y = blob_rooms()
    km = KohonenClassifier(map_shape=(6, 6), iterations=2000, fine_shift=False, min_win_share=share).fit(clouds, y)
    for room in range(2):
        points = np.concatenate([c for c, lab in zip(clouds, y) if lab == room])
        w = km.weights_[room]
        # independent count: each training point's nearest node, by a full numpy distance matrix
        winner = np.sqrt(((points[:, None, :] - w[None]) ** 2).sum(-1)).argmin(axis=1)
        wins = np.bincount(winner, minlength=len(w))
        assert np.array_equal(km.wins_[room], wins)
        assert np.array_equal(km.nodes_[room], w[wins >= share * len(points) / len(w)])  # share of the mean
        assert 0 < len(km.nodes_[room]) < len(w)  # something was pruned, something is left
    unpruned = clone(km).set_params(prune_dormant=False).fit(clouds, y)
    assert [len(n) for n in unpruned.nodes_] == [36, 36]
    assert km.synapses().connections == 2 * sum(len(n) for n in km.nodes_)
    assert unpruned.synapses().connections == unpruned.synapses().free_parameters == 2 * 2 * 36
    # paired: the same maps with and without pruning, so the pruned count is exactly the difference
    np.testing.assert_array_equal(unpruned.weights_, km.weights_)
    assert km.synapses().pruned_connections == unpruned.synapses().connections - km.synapses().connections > 0
    assert unpruned.synapses().pruned_connections == 0


# ---------------------------------------------------------------------- the declared phases
def test_prepare_gives_clouds_fitted_or_not_and_fine_shifting_is_prepare_fitted(small):
    train, y, test, y_test, runs = small
    km = KohonenClassifier(**FAST)
    assert isinstance(train, list) and train[0].shape[1] == 2 and np.allclose(train[0].min(axis=0), 0)
    km.fit(train, y)
    again = km.prepare(runs)  # the same type and values once fitted
    assert isinstance(again, list) and all(np.array_equal(a, b) for a, b in zip(again, test))
    moved = km.prepare_fitted(again)
    assert isinstance(moved, FineShifted) and moved.shifts.shape == (len(runs), 10, 2) and len(moved) == len(runs)
    assert np.array_equal(km.predict(moved), km.predict(test))
    assert np.array_equal(km.decision_function(moved), km.decision_function(test))
    assert np.array_equal(km.predict(moved), km.classes_[np.argmax(km.decision_function(test), axis=1)])
    assert np.abs(moved.shifts).max() <= 0.5 + 1e-12  # shifts stay on the lattice


def test_recall_scores_the_fine_shift_searchs_best_fit_bit_for_bit(small):
    """predict's recall of a moved cloud equals the search's own best score, and is never worse than no move;
    the scores ``prepare_fitted`` keeps are those recall computes again from the moves, bit for bit."""
    train, y, test, _, _ = small
    km = KohonenClassifier(**FAST).fit(train, y)
    moved = km.prepare_fitted(test[:3])
    kept = km.scores(moved)
    recomputed = km.scores(dataclasses.replace(moved, scores=None))
    assert np.array_equal(kept, recomputed)
    for i in range(3):
        found = fine_shift_search(test[i], km.nodes_, km.table_, km.shifts_, km.rotations_)
        assert np.array_equal(recomputed[i], found.scores)
        for room, nodes in enumerate(km.nodes_):
            assert recomputed[i, room] <= nearest_node_score(test[i], nodes)


def test_kept_scores_serve_only_the_maps_they_were_searched_on(small):
    train, y, test, _, _ = small
    km = KohonenClassifier(**FAST).fit(train, y)
    other = KohonenClassifier(**FAST, random_state=1).fit(train, y)  # other maps, the same rooms
    moved = km.prepare_fitted(test[:3])
    assert np.array_equal(other.scores(moved), other.scores(dataclasses.replace(moved, scores=None)))
    assert not np.array_equal(other.scores(moved), km.scores(moved))


def test_without_fine_shifting_scores_are_plain_mean_distances(small):
    train, y, test, _, _ = small
    km = KohonenClassifier(fine_shift=False, **FAST).fit(train, y)
    assert km.table_ is None
    scores = -km.decision_function(test[:2])
    expected = [[nearest_node_score(c, n) for n in km.nodes_] for c in test[:2]]
    assert np.array_equal(scores, expected)


def test_rotations_are_tried_when_asked(small):
    train, y, test, _, _ = small
    plain = KohonenClassifier(**FAST).fit(train, y)
    turned = clone(plain).set_params(shift_rotations_deg=(-6.0, 6.0)).fit(train, y)
    a, b = plain.scores(test[:4]), turned.scores(test[:4])
    assert np.all(b <= a)  # more candidates, never a worse best fit
    moved = turned.prepare_fitted(test[:4])
    assert set(np.unique(moved.rotations_deg)) <= {-6.0, 0.0, 6.0} and np.any(moved.rotations_deg != 0)
    i, room = np.argwhere(moved.rotations_deg != 0)[0]
    turned_cloud = rotate_about_centroid(test[i], moved.rotations_deg[i, room]) + moved.shifts[i, room]
    assert b[i, room] == nearest_node_score(turned_cloud, turned.nodes_[room])


# ---------------------------------------------------------------------- learning
@pytest.mark.slow
def test_learns_the_default_rooms_at_reduced_size(small):
    """10 built-in rooms, 4 training and 4 test sets each (seed 0): chance is 10 %."""
    train, y, test, y_test, _ = small
    km = KohonenClassifier(random_state=0).fit(train, y)
    accuracy = np.mean(km.predict(test) == y_test)
    plain = np.mean(clone(km).set_params(fine_shift=False).fit(train, y).predict(test) == y_test)
    assert accuracy >= 0.6, accuracy
    assert plain >= 0.4, plain
    assert accuracy > plain  # §5.1: fine shifting compensates small-scale translation


# ---------------------------------------------------------------------- scikit-learn behaviour
def test_seeded_deterministic_and_refit_reinitialises(small):
    train, y, _, _, _ = small
    a = KohonenClassifier(random_state=3, **FAST).fit(train, y)
    b = KohonenClassifier(random_state=3, **FAST).fit(train[::2], y[::2]).fit(train, y)
    c = KohonenClassifier(random_state=4, **FAST).fit(train, y)
    assert np.array_equal(a.weights_, b.weights_)
    assert not np.array_equal(a.weights_, c.weights_)


def test_clone_and_cross_val_score_on_clouds():
    clouds, y = blob_rooms(n_per_room=6)
    km = KohonenClassifier(map_shape=(4, 4), iterations=300, shift_range_m=0.2, random_state=0)
    assert clone(km).get_params() == km.get_params()
    scores = cross_val_score(km, clouds, y, cv=3)
    assert scores.shape == (3,) and np.all(scores >= 0.5)  # the two rooms differ grossly


def test_registered_as_kohonen():
    assert load_method("kohonen") is KohonenClassifier


@pytest.mark.parametrize("params, field", [
    ({"map_shape": (0, 5)}, "map_shape"),
    ({"map_shape": 8}, "map_shape"),
    ({"sigma": 0}, "sigma"),
    ({"iterations": 2.5}, "iterations"),
    ({"init": "grid"}, "init"),
    ({"shift_step_m": 0.0}, "shift_step_m"),
    ({"shift_range_m": 5.0, "shift_step_m": 0.01}, "shift_range_m"),
    ({"shift_rotations_deg": (200,)}, "shift_rotations_deg"),
    ({"min_win_share": -0.5}, "min_win_share"),
    ({"fine_shift": "yes"}, "fine_shift"),
])
def test_bad_params_are_refused_with_the_field_named(params, field):
    reason = KohonenClassifier.invalid_reason(params)
    assert reason is not None and reason.startswith(field)
    clouds, y = blob_rooms(n_per_room=1)
    with pytest.raises(InputError, match=field):
        KohonenClassifier(**params).fit(clouds, y)


def test_bad_inputs_are_refused():
    clouds, y = blob_rooms(n_per_room=1)
    with pytest.raises(InputError, match="list of clouds"):
        KohonenClassifier().fit(np.zeros((2, 29, 29)), y)
    with pytest.raises(InputError, match=r"X\[1\]"):
        KohonenClassifier().fit([clouds[0], np.zeros((3, 3))], y)
    with pytest.raises(InputError, match="not fitted"):
        KohonenClassifier().predict(clouds)
    with pytest.raises(InputError, match="min_win_share = 100.0: would prune every node"):
        KohonenClassifier(map_shape=(3, 3), iterations=50, min_win_share=100.0).fit(clouds, y)
    assert KohonenClassifier.invalid_reason({}) is None
