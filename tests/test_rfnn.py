"""The RFNN classifier (``gslbench.methods.rfnn.classifier``): synapse counts, grow/prune, scikit-learn behaviour, learning."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GridSearchCV, StratifiedKFold, cross_val_score

from gslbench.datasets.errors import InputError
from gslbench.methods.rfnn.classifier import RFNNClassifier


def synthetic_characters(n_per_class: int, n_classes: int = 4, shape=(29, 29), seed: int = 0):
    """Sparse random 'room characters', each set shifted by up to a pixel and with a few flipped pixels."""
    rng = np.random.default_rng(seed)
    protos = rng.random((n_classes, *shape)) < 0.08
    y = np.repeat(np.arange(n_classes), n_per_class)
    X = np.empty((len(y), *shape), dtype=np.float32)
    for i, c in enumerate(y):
        shifted = np.roll(protos[c], tuple(rng.integers(-1, 2, 2)), axis=(0, 1))
        X[i] = shifted ^ (rng.random(shape) < 0.02)
    return X, y


@pytest.fixture(scope="module")
def small():
    return synthetic_characters(8, n_classes=4, shape=(15, 15))


# ---------------------------------------------------------------------- synapses (§5.2)
@pytest.mark.parametrize("coupled, free", [(False, 100 + 4 + 25_000 + 10), (True, 100 + 4 + 4 * 10 + 10)])
def test_paper_largest_net_has_25100_connections(coupled, free):
    X, y = synthetic_characters(1, n_classes=10)
    s = RFNNClassifier(features=4, patch=5, overlap=4, coupled=coupled, max_epochs=0).fit(X, y).synapses()
    assert s.layers["input_to_hidden"]["connections"] == 100
    assert s.layers["fem_to_output"]["connections"] == 25_000
    assert s.connections == 25_100
    assert s.free_parameters == free


def test_synapse_counts_of_several_regions_match_the_parameter_tensors():
    X, y = synthetic_characters(1, n_classes=3)
    # stride 5 - 3 = 2: region 0 has (15-5)//2+1 = 6 x (29-5)//2+1 = 13 positions, region 1 8 x 13
    regions = ((0, 0, 15, 29), (10, 0, 19, 29))
    for coupled, free_out in ((False, (2 * 78 + 3 * 104) * 3 + 3), (True, (2 + 3) * 3 + 3)):
        clf = RFNNClassifier(features=(2, 3), regions=regions, overlap=3, coupled=coupled, max_epochs=0).fit(X, y)
        s = clf.synapses()
        assert s.layers["input_to_hidden"] == {"connections": 125, "free_parameters": 130, "biases": 5}
        assert s.layers["fem_to_output"]["connections"] == (2 * 78 + 3 * 104) * 3
        assert s.layers["fem_to_output"]["free_parameters"] == free_out
        assert s.free_parameters == sum(p.numel() for p in clf.network_.parameters())


# ---------------------------------------------------------------------- grow / prune (§3)
def _weights(clf):
    names = ("fwm", "hidden_bias", "out_weight")
    return {name: [p.detach().clone() for p in getattr(clf.network_, name)] for name in names}


def test_add_feature_keeps_weights_and_outputs_and_training_continues(small):
    X, y = small
    clf = RFNNClassifier(features=2, max_epochs=30, random_state=1).fit(X, y)
    before, out_before = _weights(clf), clf.decision_function(X)
    lr_before = clf.optimizer_.state[clf.network_.fwm[0]]["lr"].clone()
    clf.add_feature(region=0)
    assert clf.features_ == (3,)
    after = _weights(clf)
    for name in before:
        torch.testing.assert_close(after[name][0][:2], before[name][0], rtol=0, atol=0)
    torch.testing.assert_close(clf.optimizer_.state[clf.network_.fwm[0]]["lr"][:2], lr_before, rtol=0, atol=0)
    assert torch.equal(clf.optimizer_.state[clf.network_.fwm[0]]["lr"][2], torch.full((5, 5), clf.learning_rate))
    np.testing.assert_array_equal(clf.decision_function(X), out_before)  # new feature's output weights start at 0

    last_loss = clf.loss_curve_[-1]
    clf.set_params(warm_start=True, max_epochs=30).fit(X, y)
    assert clf.n_epochs_ == 60 and len(clf.loss_curve_) == 60
    assert clf.loss_curve_[30] <= last_loss  # continues from the current weights, not from scratch
    assert clf.loss_curve_[-1] < clf.loss_curve_[30]
    assert not torch.equal(clf.network_.fwm[0][2], after["fwm"][0][2])  # the new feature trains


def test_prune_feature_keeps_the_others_and_training_continues(small):
    X, y = small
    clf = RFNNClassifier(features=3, max_epochs=30, random_state=2).fit(X, y)
    before = _weights(clf)
    clf.prune_feature(1)
    assert clf.features_ == (2,)
    after = _weights(clf)
    for name in before:
        torch.testing.assert_close(after[name][0], before[name][0][[0, 2]], rtol=0, atol=0)
    clf.set_params(warm_start=True, max_epochs=20).fit(X, y)
    assert clf.n_epochs_ == 50
    assert clf.loss_curve_[-1] < clf.loss_curve_[30]
    assert clf.synapses().layers["input_to_hidden"]["connections"] == 2 * 25


def test_grow_and_prune_refuse_bad_requests(small):
    X, y = small
    with pytest.raises(InputError, match="not fitted"):
        RFNNClassifier().add_feature()
    clf = RFNNClassifier(features=1, max_epochs=1).fit(X, y)
    with pytest.raises(InputError, match="leaving at least one"):
        clf.prune_feature(0)
    with pytest.raises(InputError, match="region"):
        clf.add_feature(region=1)


# ---------------------------------------------------------------------- scikit-learn behaviour
def _split(dataset, split):
    idx = dataset.indices(split)
    return dataset.images[idx].astype(np.float32), dataset.labels[idx]


@pytest.mark.slow
def test_clone_cross_val_score_and_grid_search(small_dataset):
    X, y = _split(small_dataset, "train")  # 10 rooms x 4 sets: chance is 0.1
    clf = RFNNClassifier(features=1, max_epochs=100, random_state=0)
    twin = clone(clf)
    assert twin.get_params() == clf.get_params() and not hasattr(twin, "network_")
    cv = StratifiedKFold(n_splits=2, shuffle=True, random_state=0)
    scores = cross_val_score(clf, X, y, cv=cv)
    assert scores.shape == (2,) and scores.min() > 0.5
    grid = GridSearchCV(clf, {"features": [1, 2], "coupled": [False, True]}, cv=cv).fit(X, y)
    assert set(grid.best_params_) == {"features", "coupled"} and grid.best_score_ > 0.5
    assert grid.best_estimator_.features_ == (grid.best_params_["features"],)
    assert len(grid.cv_results_["mean_test_score"]) == 4


def test_learns_the_default_rooms_at_reduced_size(small_dataset):
    """The paper's network (defaults) on the 10 built-in rooms, 4 training / 4 test sets each, seed 0."""
    method = RFNNClassifier(random_state=0)
    X, y = method.prepare(small_dataset.runs("train")), small_dataset.labels[small_dataset.indices("train")]
    X_test, y_test = _split(small_dataset, "test")
    np.testing.assert_array_equal(method.prepare(small_dataset.runs("test")), X_test)
    method.fit(X, y)
    assert method.score(X, y) == 1.0
    assert method.score(X_test, y_test) >= 0.6  # chance is 0.1; the full-size protocol gives about 0.8


def test_seeded_and_deterministic(small):
    X, y = small
    a = RFNNClassifier(features=2, max_epochs=20, random_state=5).fit(X, y)
    b = RFNNClassifier(features=2, max_epochs=20, random_state=5).fit(X, y)
    c = RFNNClassifier(features=2, max_epochs=20, random_state=6).fit(X, y)
    np.testing.assert_array_equal(a.decision_function(X), b.decision_function(X))
    assert not np.array_equal(a.decision_function(X), c.decision_function(X))


def test_outputs_probabilities_and_any_image_size():
    X, y = synthetic_characters(6, n_classes=3, shape=(12, 17), seed=3)
    clf = RFNNClassifier(features=2, patch=(3, 4), overlap=(2, 2), max_epochs=80).fit(X, y + 10)
    out, proba = clf.decision_function(X), clf.predict_proba(X)
    assert out.shape == proba.shape == (18, 3) and ((out > 0) & (out < 1)).all()
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    np.testing.assert_array_equal(clf.predict(X), clf.classes_[out.argmax(axis=1)])
    assert set(clf.predict(X)) <= {10, 11, 12} and clf.score(X, y + 10) > 0.8
    with pytest.raises(InputError, match="fitted on"):
        clf.predict(np.zeros((1, 29, 29)))


@pytest.mark.parametrize("options", [dict(optimizer="rprop"), dict(optimizer="adam", learning_rate=0.01),
                                     dict(loss="cross_entropy"), dict(activation="relu"),
                                     dict(coupled=True, optimizer="rprop")])
def test_options_train(small, options):
    X, y = small
    clf = RFNNClassifier(features=2, max_epochs=100, **options).fit(X, y)
    assert clf.loss_curve_[-1] < 0.5 * clf.loss_curve_[0]
    assert clf.score(X, y) > 0.9


def test_stop_conditions(small):
    X, y = small
    clf = RFNNClassifier(features=1, optimizer="rprop", max_epochs=500, target_accuracy=1.0).fit(X, y)
    assert clf.stop_reason_ == "target_accuracy" and clf.n_epochs_ < 500 and clf.score(X, y) == 1.0
    clf = RFNNClassifier(features=1, optimizer="rprop", max_epochs=500, target_error=0.01).fit(X, y)
    assert clf.stop_reason_ == "target_error" and clf.loss_curve_[-1] <= 0.01 < clf.loss_curve_[-2]
    clf = RFNNClassifier(features=1, optimizer="adam", learning_rate=1.0, max_epochs=500, patience=3).fit(X, y)
    assert clf.stop_reason_ == "patience" and clf.n_epochs_ < 500
    clf = RFNNClassifier(features=1, max_epochs=7).fit(X, y)
    assert clf.stop_reason_ == "max_epochs" and clf.n_epochs_ == 7


@pytest.mark.parametrize("params, match", [
    (dict(overlap=5), "overlap"), (dict(patch=0), "patch"), (dict(features=0), "features"),
    (dict(features=(1, 2)), "features"), (dict(regions=((0, 0, 30, 29),)), "inside"),
    (dict(regions=((0, 0, 4, 29),)), "smaller than patch"), (dict(optimizer="sgd"), "optimizer"),
    (dict(loss="hinge"), "loss"), (dict(activation="tanh"), "activation"), (dict(max_epochs=-1), "max_epochs"),
    (dict(targets=(0.9, 0.1)), "targets"), (dict(learning_rate=0), "learning_rate"), (dict(patience=0), "patience"),
    (dict(target_accuracy=2.0), "target_accuracy"), (dict(phi=1.0), "phi"),
])
def test_bad_params_are_refused(params, match):
    X, y = synthetic_characters(1, n_classes=2)
    with pytest.raises(InputError, match=match):
        RFNNClassifier(**params).fit(X, y)
    assert match in RFNNClassifier.invalid_reason(params)


def test_bad_inputs_are_refused():
    with pytest.raises(NotFittedError):
        RFNNClassifier().predict(np.zeros((1, 29, 29)))
    with pytest.raises(InputError, match="n_sets, H, W"):
        RFNNClassifier().fit(np.zeros((4, 29 * 29)), np.arange(4))
    with pytest.raises(InputError, match="at least 2"):
        RFNNClassifier().fit(np.zeros((2, 29, 29)), [0, 0])
    assert RFNNClassifier.invalid_reason({"features": 4, "coupled": True}) is None
