"""The unknown-room threshold chosen on training data: folds, the acceptance threshold, the k-fold loop."""

from __future__ import annotations

import math

import numpy as np

from gslbench.benchmark.harness.operating_point import acceptance_threshold, fold_of, training_threshold
from gslbench.datasets.source import Split


def test_folds_cycle_within_each_room():
    labels = np.array([0, 0, 0, 0, 0, 1, 1, 1, 1, 1])
    assert list(fold_of(labels, 4)) == [0, 1, 2, 3, 0, 0, 1, 2, 3, 0]


def test_the_threshold_accepts_the_asked_share():
    scores = np.arange(20.0)
    t = acceptance_threshold(scores, 0.95)
    assert t == 1.0 and np.mean(scores >= t) == 0.95
    assert acceptance_threshold(scores, 0.0) == math.inf


class Memorizer:
    """Scores a set by its distance to the nearest training image (minus): held-out sets score lower."""

    def prepare(self, runs):
        raise AssertionError("images only")

    def fit(self, X, y):
        self.train_ = np.asarray(X, float).reshape(len(X), -1)
        self.fits = getattr(self, "fits", 0) + 1
        return self

    def decision_function(self, X):
        d = ((np.asarray(X, float).reshape(len(X), -1)[:, None] - self.train_[None]) ** 2).sum(-1)
        return -d.min(axis=1, keepdims=True)


def test_the_threshold_comes_from_held_out_training_sets_only():
    rng = np.random.default_rng(0)
    images = rng.normal(size=(40, 2, 2))
    train = Split(labels=np.repeat([0, 1], 20), classes=("a", "b"), images=images)
    made = []

    def make():
        made.append(Memorizer())
        return made[-1]

    def score(est, X, n):
        return est.decision_function(X).max(axis=1)

    t = training_threshold(make, train, score, folds=4)
    assert len(made) == 4 and all(m.fits == 1 and len(m.train_) == 30 for m in made)  # 3 of 4 folds each
    assert t < 0  # held out: no set is its own nearest neighbour (a model scoring its own training sets gives 0)
    pooled = np.concatenate([score(m, images[fold_of(train.labels, 4) == f], 0) for f, m in enumerate(made)])
    assert t == acceptance_threshold(pooled, 0.95)
    assert training_threshold(make, train, lambda est, X, n: None) is None  # no score, no threshold
