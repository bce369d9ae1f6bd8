"""The handwritten-digits dataset of the §5.2 study: real handwriting for the image methods.

The paper leaves open whether the RFNN "can perform as well as the OCR network on the same
handwritten data" (§5.2). scikit-learn's bundled ``load_digits`` (the UCI optical recognition
of handwritten digits test set: 1797 images of 8 x 8 pixels, each pixel the count 0-16 of
set pixels in a 4 x 4 block of a 32 x 32 bitmap; shipped with scikit-learn, no download) gives
such data. The OCR network of §5.2 reads binary images, so by default the counts are binarized
at >= 8 (a block at least half set); ``binary=False`` scales them to [0, 1] instead.
"""

from __future__ import annotations

import functools

import numpy as np
from sklearn.datasets import load_digits
from sklearn.model_selection import train_test_split

#: pixel count (of 16) from which a binarized pixel is set
BINARY_THRESHOLD = 8
#: the class names, label order
DIGIT_NAMES = tuple(str(d) for d in range(10))


@functools.lru_cache(maxsize=2)
def digit_images(binary: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Every digit image and its label.

    Parameters
    ----------
    binary : bool
        Binarize at >= :data:`BINARY_THRESHOLD` (values 0 and 1), else scale the counts by 1/16.

    Returns
    -------
    images : ndarray of shape (1797, 8, 8), float32
        Row 0 is the top of the digit. Read-only (the result is cached).
    labels : ndarray of shape (1797,), int64
        The digit, 0-9.
    """
    data = load_digits()
    counts = data.images
    images = (counts >= BINARY_THRESHOLD) if binary else counts / 16.0
    images = np.ascontiguousarray(images, dtype=np.float32)
    labels = data.target.astype(np.int64)
    images.flags.writeable = labels.flags.writeable = False
    return images, labels


def digit_split(seed: int, binary: bool = True, test_fraction: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A stratified train/test split of the digits, the same for the same seed.

    Parameters
    ----------
    seed : int
        The dataset seed (``random_state`` of :func:`sklearn.model_selection.train_test_split`).
    binary : bool
        See :func:`digit_images`.
    test_fraction : float
        Fraction of the images in the test split; every digit in the same proportion.

    Returns
    -------
    x_train : ndarray of shape (n_train, 8, 8), float32
    y_train : ndarray of shape (n_train,), int64
    x_test : ndarray of shape (n_test, 8, 8), float32
    y_test : ndarray of shape (n_test,), int64
    """
    images, labels = digit_images(binary)
    index = np.arange(len(labels))
    train, test = train_test_split(index, test_size=test_fraction, stratify=labels, random_state=seed)
    return images[train], labels[train], images[test], labels[test]
