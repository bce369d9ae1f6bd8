"""Echoes on the walls of a square room, for the tests of the tour methods."""

from __future__ import annotations

import numpy as np


def square_echoes(side: float, rng: np.random.Generator, n: int = 120) -> np.ndarray:
    """``n`` points on the walls of a ``side`` x ``side`` square with its south-west corner at the
    origin, each with 2 cm of noise, shape (n, 2)."""
    t = rng.random(n) * 4
    wall = t.astype(int)
    f = t - wall
    xy = np.select([wall[:, None] == k for k in range(4)],
                   [np.c_[f, 0 * f], np.c_[1 + 0 * f, f], np.c_[1 - f, 1 + 0 * f], np.c_[0 * f, 1 - f]]) * side
    return xy + rng.normal(0, 0.02, xy.shape)
