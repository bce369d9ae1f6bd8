"""The MLP baseline (``gslbench.methods.mlp``): synapse counts, learning, scikit-learn behaviour."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.model_selection import cross_val_score

from gslbench.datasets.errors import InputError
from gslbench.methods.base import load_method
from gslbench.methods.mlp import MLPClassifier

#: the few-epoch fits below stop before convergence on purpose
few_epochs = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


@pytest.fixture(scope="module")
def small(small_dataset):
    d = small_dataset
    m = MLPClassifier()
    return m.prepare(d.runs("train")), d.labels[d.indices("train")], m.prepare(d.runs("test")), d.labels[d.indices("test")]


@few_epochs
def test_synapses_of_two_hidden_layers_by_hand(small):
    X, y, _, _ = small
    s = MLPClassifier(hidden_layer_sizes=(7, 3), max_iter=5).fit(X, y).synapses()
    assert s.layers == {
        "hidden 1": {"connections": 841 * 7, "free_parameters": 841 * 7 + 7},
        "hidden 2": {"connections": 7 * 3, "free_parameters": 7 * 3 + 3},
        "output": {"connections": 3 * 10, "free_parameters": 3 * 10 + 10},
    }
    assert (s.connections, s.free_parameters) == (5887 + 21 + 30, 5894 + 24 + 40)


def test_learns_the_default_rooms_at_reduced_size(small):
    """10 built-in rooms, 4 training and 4 test sets each (seed 0): chance is 10 %."""
    X, y, Xt, yt = small
    clf = MLPClassifier(random_state=0).fit(X, y)
    assert np.mean(clf.predict(Xt) == yt) >= 0.4
    assert np.allclose(clf.predict_proba(Xt).sum(axis=1), 1)


def test_seeded_and_deterministic(small):
    X, y, Xt, _ = small
    a, b = MLPClassifier(random_state=1).fit(X, y), MLPClassifier(random_state=1).fit(X, y)
    c = MLPClassifier(random_state=2).fit(X, y)
    assert np.array_equal(a.predict_proba(Xt), b.predict_proba(Xt))
    assert not np.array_equal(a.predict_proba(Xt), c.predict_proba(Xt))


@few_epochs
def test_clone_and_cross_val_score(small):
    X, y, _, _ = small
    clf = MLPClassifier(hidden_layer_sizes=16, max_iter=50)
    assert clone(clf).get_params() == clf.get_params()
    scores = cross_val_score(clf, X, y, cv=2)
    assert scores.shape == (2,) and np.all(scores > 0.3), scores  # ten rooms: chance is 0.1


def test_registered_as_mlp():
    assert load_method("mlp") is MLPClassifier


@pytest.mark.parametrize("params, field", [
    ({"hidden_layer_sizes": (5, 5, 5)}, "hidden_layer_sizes"),
    ({"hidden_layer_sizes": 0}, "hidden_layer_sizes"),
    ({"activation": "gelu"}, "activation"),
    ({"solver": "rprop"}, "solver"),
    ({"alpha": -1.0}, "alpha"),
    ({"max_iter": 0}, "max_iter"),
])
def test_bad_params_are_refused_with_the_field_named(params, field, small):
    reason = MLPClassifier.invalid_reason(params)
    assert reason is not None and reason.startswith(field)
    X, y, _, _ = small
    with pytest.raises(InputError, match=field):
        MLPClassifier(**params).fit(X, y)


def test_bad_inputs_are_refused(small):
    X, y, _, _ = small
    with pytest.raises(InputError, match="images"):
        MLPClassifier().fit(X.reshape(len(X), -1), y)
    with pytest.raises(InputError, match="one label per image"):
        MLPClassifier().fit(X, y[:-1])
    assert MLPClassifier.invalid_reason({}) is None
