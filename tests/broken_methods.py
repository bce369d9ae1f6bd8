"""Methods that break one rule of the Method contract each, for tests/test_checks.py.

A module of its own (not a test module) so that ``check_method``'s fresh interpreter can import
them by name.
"""

from __future__ import annotations

import numpy as np

from gslbench.methods.base import ImageMethod
from gslbench.methods.constraints import Integer, Options
from gslbench.methods.search_space import Choice, IntRange


class Centroids(ImageMethod):
    """A correct method: one mean image per room, the nearest mean wins."""

    parameter_constraints = {"metric": [Options("euclidean", "manhattan")], "random_state": [None, Integer(0)]}

    def __init__(self, metric: str = "euclidean", random_state: int | None = 0):
        self.metric = metric
        self.random_state = random_state

    def fit(self, X, y):
        self.check_params()
        flat, y = np.asarray(X, dtype=np.float64).reshape(len(X), -1), np.asarray(y)
        self.classes_ = np.unique(y)
        self.means_ = np.stack([flat[y == c].mean(axis=0) for c in self.classes_])
        return self

    def predict(self, X):
        diff = np.asarray(X, dtype=np.float64).reshape(len(X), -1)[:, None] - self.means_[None]
        dist = np.abs(diff).sum(-1) if self.metric == "manhattan" else (diff**2).sum(-1)
        return self.classes_[np.argmin(dist, axis=1)]


class Undeclared(Centroids):
    """``random_state`` has no constraint."""

    parameter_constraints = {"metric": [Options("euclidean", "manhattan")]}


class SearchesOutside(Centroids):
    """A search space that reaches values its constraints refuse."""

    search_space = {"metric": Choice("euclidean", "cosine"), "random_state": IntRange(-1, 3)}


class SearchesWithoutItsDefault(Centroids):
    """A search space inside the constraints that leaves out the default (trial 0 of a tuning study)."""

    search_space = {"metric": Choice("manhattan")}


class ChangesParams(Centroids):
    """Stores ``metric`` changed (scikit-learn's rule: store unchanged)."""

    def __init__(self, metric: str = "euclidean", random_state: int | None = 0):
        self.metric = metric.upper()
        self.random_state = random_state


class ClassifiesInPrepare(Centroids):
    """gslbench's old Kohonen: a fitted ``prepare`` returns the classification, another type."""

    def prepare(self, runs):
        images = super().prepare(runs)
        return list(self.predict(images)) if hasattr(self, "means_") else images


class FitSkipsValidation(Centroids):
    """``fit`` never checks its parameters."""

    def fit(self, X, y):
        flat, y = np.asarray(X, dtype=np.float64).reshape(len(X), -1), np.asarray(y)
        self.classes_ = np.unique(y)
        self.means_ = np.stack([flat[y == c].mean(axis=0) for c in self.classes_])
        return self


class Unseeded(Centroids):
    """Predictions depend on an unseeded random draw."""

    def predict(self, X):
        return np.random.default_rng().choice(self.classes_, size=len(X))


class BadSynapses(Centroids):
    """Its layers do not add up to its total."""

    def synapses(self):
        from gslbench.methods.base import Synapses

        return Synapses(connections=10, free_parameters=10, layers={"means": {"connections": 3, "free_parameters": 10}})


class ReadsTheTruth(Centroids):
    """Imports the simulator when it fits."""

    def fit(self, X, y):
        import gslbench.datasets.simulator.geometry  # noqa: F401 -- the violation under test

        return super().fit(X, y)
