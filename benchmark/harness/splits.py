"""What a cell trains and tests on: a method's input and the true labels, rooms or digits.

A :class:`Split` holds either runs (the method's ``prepare`` turns them into its input, timed as
preprocessing) or images given as they are (the digits: no preprocessing phase). With unknown
rooms, the withheld rooms' training sets are left out, their test sets keep label -1, and the
other rooms are relabelled 0..k-1 in the room set's order, which is the trained model's class
order (:attr:`Split.classes`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from gslbench.datasets.dataset import Dataset, Run

from gslbench.datasets.digits.images import DIGIT_NAMES, digit_split
from gslbench.benchmark.harness.dataset_options import DatasetOptions

#: the label of a test set whose room the model was not trained on
UNKNOWN = -1


@dataclass(frozen=True)
class Split:
    """One side of a cell (module docstring).

    Attributes
    ----------
    labels : ndarray of shape (n_sets,), int64
        True labels in :attr:`classes` order; :data:`UNKNOWN` for a room the model never saw.
    classes : tuple of str
        Class names, label order (the trained model's classes).
    runs : list of Run, or None
        The sets as the robot knows them (rooms), for the method's ``prepare``.
    images : ndarray of shape (n_sets, H, W), or None
        The method's input itself (digits).
    """

    labels: np.ndarray
    classes: tuple[str, ...]
    runs: list[Run] | None = None
    images: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.labels)

    def inputs(self, estimator: Any) -> tuple[Any, float]:
        """The estimator's input ``X`` and the seconds its ``prepare`` took (0 for given images)."""
        if self.runs is None:
            return self.images, 0.0
        t0 = time.perf_counter()
        X = estimator.prepare(self.runs)
        return X, time.perf_counter() - t0


def room_split(data: Dataset, split: str, unknown_rooms: Sequence[str] = ()) -> Split:
    """The ``split`` sets of a rooms dataset, without the unknown rooms' training sets.

    Raises
    ------
    ValueError
        If an unknown room is not a room of ``data``.
    """
    names = [str(r) for r in data.rooms]
    missing = sorted(set(unknown_rooms) - set(names))
    if missing:
        raise ValueError(f"unknown_rooms {missing} are not rooms of the dataset ({', '.join(names)})")
    known = [i for i, name in enumerate(names) if name not in unknown_rooms]
    relabel = np.full(len(names), UNKNOWN, dtype=np.int64)
    relabel[known] = np.arange(len(known))
    index = data.indices(split)
    labels = relabel[data.labels[index]]
    if split == "train":  # the withheld rooms are never trained on
        index, labels = index[labels != UNKNOWN], labels[labels != UNKNOWN]
    return Split(labels=labels, classes=tuple(names[i] for i in known), runs=[data.run(int(i)) for i in index])


def digits_splits(seed: int, options: DatasetOptions) -> tuple[Split, Split]:
    """The (train, test) splits of the handwritten digits for a dataset seed."""
    x_train, y_train, x_test, y_test = digit_split(seed, options.digits_binary, options.digits_test_fraction)
    return (Split(labels=y_train, classes=DIGIT_NAMES, images=x_train),
            Split(labels=y_test, classes=DIGIT_NAMES, images=x_test))


def validation_splits(data: Dataset, k: int, unknown_rooms: Sequence[str] = ()) -> tuple[Split, Split]:
    """(train, validation): each room's training sets without, and then only, its last ``k``.

    For tuning studies (``[dataset] validation = k``): the held-out training runs take the place
    of the test sets, so a default is chosen without looking at any test set.
    """
    train = room_split(data, "train", unknown_rooms)
    position = np.zeros(len(train), dtype=np.int64)
    for label in np.unique(train.labels):
        where = np.flatnonzero(train.labels == label)
        position[where] = np.arange(len(where)) - len(where)  # -k .. -1: the room's last k runs
    held = position >= -k

    def part(mask: np.ndarray) -> Split:
        runs = [r for r, m in zip(train.runs, mask) if m]
        return Split(labels=train.labels[mask], classes=train.classes, runs=runs)

    return part(~held), part(held)
