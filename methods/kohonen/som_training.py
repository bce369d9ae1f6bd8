"""MiniSom's online training, compiled: the same weights, bit for bit, without its per-sample Python loop.

The Kohonen method trains one ``MiniSom`` map per room (:mod:`minisom`, the well-kept library
the method is built on). ``MiniSom.train`` spends almost all its time in Python overhead: each of
the 10,000 iterations makes a dozen small numpy calls on an 8 x 8 map (issue 27: the Kohonen's
training was 154 of the paper replication's 780 CPU seconds). :func:`train_som` runs the same
iterations in one compiled loop, for the configuration the method uses (rectangular topology,
Gaussian neighbourhood, Euclidean activation, MiniSom's default ``asymptotic_decay`` of the
learning rate and of sigma, one iteration per sample, samples in a random order):

* the order: MiniSom's own ``_build_iteration_indexes`` with the map's ``RandomState``, so the
  generator is drawn exactly as by ``train`` (and MiniSom's own checks of the arguments);
* the winner: the first node (row-major) of least ``sqrt(dx*dx + dy*dy)``, as
  ``linalg.norm(x - w, axis=-1).argmin()``;
* the update, with ``eta = lr / (1 + t / (T / 2))`` and ``sig = sigma / (1 + t / (T / 2))``:
  ``w[a, b] += (exp(-(a - i)**2 / d) * exp(-(b - j)**2 / d) * eta) * (x - w[a, b])`` with
  ``d = 2 * sig * sig``, each operation in numpy's order (the same IEEE operations, libm's
  ``exp`` in both), so every weight equals MiniSom's.

``tests/test_som_training.py`` checks the weights against ``MiniSom.train`` bit for bit (``==``)
on random data and on room-shaped clouds.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

if TYPE_CHECKING:
    from minisom import MiniSom


@numba.njit(cache=True)
def _train(weights: np.ndarray, data: np.ndarray, order: np.ndarray, sigma: float, learning_rate: float) -> None:
    rows, cols = weights.shape[0], weights.shape[1]
    half = len(order) / 2
    for t in range(len(order)):
        x0 = data[order[t], 0]
        x1 = data[order[t], 1]
        best = np.inf
        wi = 0
        wj = 0
        for a in range(rows):
            for b in range(cols):
                d0 = x0 - weights[a, b, 0]
                d1 = x1 - weights[a, b, 1]
                dist = math.sqrt(d0 * d0 + d1 * d1)
                if dist < best:
                    best = dist
                    wi = a
                    wj = b
        eta = learning_rate / (1 + t / half)
        sig = sigma / (1 + t / half)
        d = 2 * sig * sig
        for a in range(rows):
            da = a - wi
            ga = math.exp(-(da * da) / d)
            for b in range(cols):
                db = b - wj
                g = ga * math.exp(-(db * db) / d) * eta
                weights[a, b, 0] += g * (x0 - weights[a, b, 0])
                weights[a, b, 1] += g * (x1 - weights[a, b, 1])


def train_som(som: "MiniSom", data: np.ndarray, iterations: int) -> None:
    """Train ``som`` (a ``minisom.MiniSom`` of 2-D inputs, initialised) on ``data`` in place, as
    ``som.train(data, iterations, random_order=True)`` does (module docstring).

    Parameters
    ----------
    som : minisom.MiniSom
        Rectangular, Gaussian neighbourhood, Euclidean activation, default decay functions.
    data : ndarray of shape (n_samples, 2)
    iterations : int
        At least 1.
    """
    from minisom import _build_iteration_indexes

    data = np.ascontiguousarray(data, dtype=np.float64)
    som._check_iteration_number(iterations)
    som._check_input_len(data)
    order = _build_iteration_indexes(len(data), int(iterations), False, som._random_generator, False)
    weights = som._weights
    if weights.dtype != np.float64 or not weights.flags.c_contiguous or weights.shape[2] != 2:
        raise ValueError(f"a map of float64 weights of shape (rows, cols, 2) is needed, not {weights.dtype} {weights.shape}")
    _train(weights, data, order, float(som._sigma), float(som._learning_rate))
