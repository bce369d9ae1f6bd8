"""The LeNet-style CNN baseline (``gslbench.methods.cnn``): LeCun's counts by hand, learning, determinism."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.model_selection import cross_val_score

from gslbench.datasets.errors import InputError
from gslbench.methods.base import load_method
from gslbench.methods.cnn import LeNetClassifier


@pytest.fixture(scope="module")
def small(small_dataset):
    d = small_dataset
    m = LeNetClassifier()
    return m.prepare(d.runs("train")), d.labels[d.indices("train")], m.prepare(d.runs("test")), d.labels[d.indices("test")]


def test_synapses_of_a_small_network_by_hand(small):
    X, y, _, _ = small
    clf = LeNetClassifier(maps=(2, 3), kernel=3, hidden=4, pad_to=30, epochs=1).fit(X, y)
    s = clf.synapses()
    # 30x30 input; C1 3x3 -> 2 maps 28x28; S2 -> 14x14; C3 3x3 over both maps -> 3 maps 12x12; S4 -> 6x6;
    # F5: 3*6*6 = 108 -> 4; output 4 -> 10. Connections exclude biases; shared weights count per use.
    assert s.layers["C1"] == {"connections": 28 * 28 * 2 * 9, "free_parameters": 2 * (9 + 1), "units": 1568}
    assert s.layers["S2"] == {"connections": 14 * 14 * 2 * 4, "free_parameters": 2 * 2, "units": 392}
    assert s.layers["C3"] == {"connections": 12 * 12 * 3 * (2 * 9), "free_parameters": 3 * (2 * 9 + 1), "units": 432}
    assert s.layers["S4"] == {"connections": 6 * 6 * 3 * 4, "free_parameters": 3 * 2, "units": 108}
    assert s.layers["F5"] == {"connections": 108 * 4, "free_parameters": 108 * 4 + 4, "units": 4}
    assert s.layers["output"] == {"connections": 4 * 10, "free_parameters": 4 * 10 + 10, "units": 10}
    assert s.connections == 14112 + 1568 + 7776 + 432 + 432 + 40 == 24360
    assert s.free_parameters == 20 + 4 + 57 + 6 + 436 + 50 == 573
    assert s.free_parameters == sum(p.numel() for p in clf.network_.parameters())


def test_default_is_lenet1_like(small):
    X, y, _, _ = small
    s = LeNetClassifier(epochs=0).fit(X, y).synapses()
    assert list(s.layers) == ["C1", "S2", "C3", "S4", "output"]
    assert (s.connections, s.free_parameters) == (205_736, 4_358)


def test_learns_the_default_rooms_at_reduced_size(small):
    """10 built-in rooms, 4 training and 4 test sets each (seed 0): chance is 10 %."""
    X, y, Xt, yt = small
    clf = LeNetClassifier(random_state=0).fit(X, y)
    assert np.mean(clf.predict(Xt) == yt) >= 0.6
    assert clf.loss_curve_[-1] < clf.loss_curve_[0]
    assert np.allclose(clf.predict_proba(Xt).sum(axis=1), 1, atol=1e-5)


def test_seeded_deterministic_and_leaves_torch_state_alone(small):
    X, y, Xt, _ = small
    threads, rng = torch.get_num_threads(), torch.get_rng_state()
    a = LeNetClassifier(epochs=3, random_state=1).fit(X, y)
    assert torch.get_num_threads() == threads and torch.equal(torch.get_rng_state(), rng)
    b = LeNetClassifier(epochs=3, random_state=1).fit(X, y)
    c = LeNetClassifier(epochs=3, random_state=2).fit(X, y)
    assert np.array_equal(a.decision_function(Xt), b.decision_function(Xt))
    assert not np.array_equal(a.decision_function(Xt), c.decision_function(Xt))


def test_clone_and_cross_val_score(small):
    X, y, _, _ = small
    clf = LeNetClassifier(epochs=5)
    assert clone(clf).get_params() == clf.get_params()
    scores = cross_val_score(clf, X, y, cv=2)
    assert scores.shape == (2,) and np.all(scores > 0.3), scores  # ten rooms: chance is 0.1


def test_registered_as_cnn():
    assert load_method("cnn") is LeNetClassifier


@pytest.mark.parametrize("params, field", [
    ({"maps": (4,)}, "maps"),
    ({"kernel": 0}, "kernel"),
    ({"kernel": 13}, "kernel"),  # C3 would be empty on the 32 x 32 input
    ({"pad_to": 28}, "pad_to"),
    ({"hidden": -1}, "hidden"),
    ({"learning_rate": -0.1}, "learning_rate"),
])
def test_bad_params_are_refused_with_the_field_named(params, field, small):
    reason = LeNetClassifier.invalid_reason(params)
    assert reason is not None and reason.startswith(field)
    X, y, _, _ = small
    with pytest.raises(InputError, match=field):
        LeNetClassifier(**params).fit(X, y)


def test_bad_inputs_are_refused(small):
    X, y, _, _ = small
    clf = LeNetClassifier(epochs=0).fit(X, y)
    with pytest.raises(InputError, match="fitted on"):
        clf.predict(X[:, :20, :20])
    with pytest.raises(InputError, match="images"):
        clf.fit(X.reshape(len(X), -1), y)
    assert LeNetClassifier.invalid_reason({}) is None
