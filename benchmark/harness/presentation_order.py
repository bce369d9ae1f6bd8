"""The seeded order in which a cell's test sets are handed to a method.

Datasets store their test sets room by room, so a method that sees a whole batch could read the
labels from the positions. The harness therefore hands every test split to ``prepare`` and
``predict`` in a random order seeded by the test dataset's key (the same order for every
method and every run), and puts the predictions and scores back in the stored order before
they are recorded.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gslbench.datasets.source import Split


def shuffled_order(dataset_key: str, n_sets: int) -> np.ndarray:
    """A permutation of ``range(n_sets)`` seeded by a 16-hex-digit dataset key."""
    return np.random.default_rng(int(dataset_key, 16)).permutation(n_sets)


def take(split: Split, order: np.ndarray) -> Split:
    """The split's sets in the given order (runs or images, and their labels)."""
    return dataclasses.replace(
        split,
        labels=split.labels[order],
        runs=None if split.runs is None else [split.runs[i] for i in order],
        images=None if split.images is None else split.images[order],
    )


def restore(values: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Values computed in ``order`` (``values[j]`` belongs to set ``order[j]``), back in stored order."""
    out = np.empty_like(values)
    out[order] = values
    return out
