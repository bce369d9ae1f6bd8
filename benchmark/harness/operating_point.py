"""The unknown-room operating point, chosen on training data only.

A model trained without some rooms rejects a test set as unknown when its top class score is
below a threshold. Reading that threshold off the test scores would use the test sets to tune
it. Here it is chosen on the training sets: a k-fold split of each room's training runs (run
``j`` of a room goes to fold ``j mod k``), a fresh estimator fitted on the other folds scores the
held-out runs, and the threshold accepts :data:`ACCEPTANCE` of those out-of-fold scores. The
report then states what that threshold does on the test sets: the known rooms' sets it accepts
and the unknown room's sets it lets through (false positives).
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from gslbench.datasets.source import Split, index_in_class

#: folds of the training runs (4: each fold model sees 12 of 16 runs per room)
FOLDS = 4
#: the share of known rooms' held-out training sets the threshold accepts
ACCEPTANCE = 0.95


def _subset(split: Split, mask: np.ndarray) -> Split:
    runs = None if split.runs is None else [r for r, m in zip(split.runs, mask) if m]
    images = None if split.images is None else split.images[mask]
    return Split(labels=split.labels[mask], classes=split.classes, runs=runs, images=images)


def fold_of(labels: np.ndarray, folds: int) -> np.ndarray:
    """The fold of each training set: its index among its room's sets, modulo ``folds``."""
    return index_in_class(labels) % folds


def acceptance_threshold(scores: np.ndarray, acceptance: float = ACCEPTANCE) -> float:
    """The highest threshold that accepts (score >= threshold) at least ``acceptance`` of ``scores``."""
    ranked = np.sort(np.asarray(scores, dtype=np.float64))[::-1]
    n_accept = math.ceil(acceptance * len(ranked) - 1e-9)
    return math.inf if n_accept == 0 else float(ranked[n_accept - 1])


def training_threshold(make_estimator: Callable[[], Any], train: Split,
                       score: Callable[[Any, Any, int], np.ndarray | None],
                       folds: int = FOLDS, acceptance: float = ACCEPTANCE) -> float | None:
    """The top-score threshold chosen by ``folds``-fold cross-validation over the training sets.

    Parameters
    ----------
    make_estimator : callable
        A fresh, unfitted estimator of the cell (same params and ``random_state``).
    train : Split
        The cell's training sets (known rooms only).
    score : callable
        ``score(estimator, X, n_sets)`` -> each prepared set's top class score, or None when the
        estimator has no score.
    folds, acceptance : int, float

    Returns
    -------
    float or None
        None when the method has no score to threshold.
    """
    fold = fold_of(train.labels, folds)
    pooled = []
    for f in range(folds):
        if not (fold == f).any():  # fewer runs per room than folds
            continue
        estimator = make_estimator()
        X, _ = _subset(train, fold != f).inputs(estimator)
        estimator.fit(X, train.labels[fold != f])
        held = _subset(train, fold == f)
        Xh, _ = held.inputs(estimator)
        top = score(estimator, Xh, len(held))
        if top is None:
            return None
        pooled.append(np.asarray(top, dtype=np.float64))
    return acceptance_threshold(np.concatenate(pooled), acceptance)
