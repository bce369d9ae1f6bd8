"""A third-party gslbench plugin: a nearest-centroid classifier of room characters.

It shows everything a plugin author writes: subclass :class:`gslbench.methods.base.ImageMethod` (which
provides ``prepare``: gross shifting and digitization), declare each parameter's constraints in
``parameter_constraints``, store the parameters unchanged in ``__init__``, and write ``fit``
(which starts with ``self.check_params()``) and ``predict``; optionally declare the ranges that
``gslbench tune`` searches in ``search_space`` (inside the constraints). Register the class in your own
``pyproject.toml`` under the entry-point group ``gslbench.methods``, then run
``gslbench check nearest-centroid``.

``RaisesInFit`` is a deliberately broken method for gslbench's failed-row test.
"""

from __future__ import annotations

import numpy as np

from gslbench.methods.base import ImageMethod, Synapses
from gslbench.methods.constraints import InstanceOf, Options, Real
from gslbench.methods.search_space import Choice, FloatRange


class NearestCentroid(ImageMethod):
    """Each room is the mean of its training characters; a set goes to the nearest mean.

    Parameters
    ----------
    metric : {"euclidean", "manhattan"}
        Distance between a character and a room's mean character.
    shrink : float
        Fraction in [0, 1) by which each mean is pulled toward the overall mean.
    """

    # read by check_params (the harness skips a cell whose params it refuses) and `gslbench methods`
    parameter_constraints = {"metric": [Options("euclidean", "manhattan")], "shrink": [Real(0, 1, closed="left")]}
    # what `gslbench tune` searches (optional; checked to lie inside the constraints by `gslbench check`)
    search_space = {"metric": Choice("euclidean", "manhattan"), "shrink": FloatRange(0.0, 0.9)}

    def __init__(self, metric: str = "euclidean", shrink: float = 0.0):
        self.metric = metric
        self.shrink = shrink

    def fit(self, X: np.ndarray, y: np.ndarray) -> "NearestCentroid":
        """Learn one mean character per room from images of shape (n_sets, 29, 29)."""
        self.check_params()  # InputError naming a bad parameter
        flat = np.asarray(X, dtype=np.float64).reshape(len(X), -1)
        y = np.asarray(y)
        self.classes_ = np.unique(y)
        means = np.stack([flat[y == c].mean(axis=0) for c in self.classes_])
        self.centroids_ = (1 - self.shrink) * means + self.shrink * flat.mean(axis=0)
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        """The room of the nearest mean for each image of shape (n_sets, 29, 29)."""
        flat = np.asarray(X, dtype=np.float64).reshape(len(X), -1)
        diff = flat[:, None, :] - self.centroids_[None, :, :]
        dist = np.abs(diff).sum(-1) if self.metric == "manhattan" else (diff**2).sum(-1)
        return self.classes_[np.argmin(dist, axis=1)]

    def synapses(self) -> Synapses:
        """One stored value per pixel and room; no connections between neurons."""
        n = int(self.centroids_.size)
        return Synapses(connections=0, free_parameters=n, layers={"centroids": {"connections": 0, "free_parameters": n}})


class RaisesInFit(ImageMethod):
    """A broken method: ``fit`` always raises (gslbench records a failed row and goes on).

    Parameters
    ----------
    message : str
        Text of the raised error.
    """

    parameter_constraints = {"message": [InstanceOf(str, "string")]}

    def __init__(self, message: str = "this plugin always fails in fit"):
        self.message = message

    def fit(self, X: np.ndarray, y: np.ndarray) -> "RaisesInFit":
        """Raise :class:`RuntimeError`."""
        raise RuntimeError(self.message)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Never reached."""
        raise RuntimeError(self.message)
