"""Room-character preprocessing shared by every method: gross shifting and digitization (paper §4.3)."""

from __future__ import annotations

import numpy as np

#: The paper's problem space (§4): 29 x 29 binary pixels over 16 m (x, wide) by 12.7 m (y, long).
SPACE_WIDTH_M = 16.0
SPACE_HEIGHT_M = 12.7
IMAGE_SHAPE = (29, 29)


def gross_shift(points: np.ndarray) -> np.ndarray:
    """Subtract the minimum x and minimum y from every point (paper §4.3, figure 11).

    Parameters
    ----------
    points : ndarray of shape (n_points, 2)
        Mapped sonar points in any frame.

    Returns
    -------
    ndarray of shape (n_points, 2)
        The points moved so that min x = min y = 0. An empty cloud is returned unchanged.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return pts.copy()
    return pts - pts.min(axis=0)


def digitize(
    points: np.ndarray,
    shape: tuple[int, int] = IMAGE_SHAPE,
    width: float = SPACE_WIDTH_M,
    height: float = SPACE_HEIGHT_M,
) -> tuple[np.ndarray, int]:
    """Turn a (gross-shifted) cloud into a binary image: a pixel is 1 if any point falls in it (§4.3).

    Pixel (row, col) covers x in [col * width / n_cols, (col + 1) * width / n_cols) and
    y in [row * height / n_rows, ...): row 0 is the south edge, column 0 the west edge.

    Parameters
    ----------
    points : ndarray of shape (n_points, 2)
        Points in metres, normally after :func:`gross_shift`.
    shape : (n_rows, n_cols)
        Image size; the paper's is 29 x 29.
    width, height : float
        Extent of the problem space in metres (x and y).

    Returns
    -------
    image : ndarray of shape ``shape``, dtype uint8
        The binary room character.
    n_dropped : int
        How many points fell outside [0, width) x [0, height) and were dropped.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n_rows, n_cols = shape
    col = np.floor(pts[:, 0] * (n_cols / width)).astype(np.int64)
    row = np.floor(pts[:, 1] * (n_rows / height)).astype(np.int64)
    inside = (col >= 0) & (col < n_cols) & (row >= 0) & (row < n_rows)
    image = np.zeros(shape, dtype=np.uint8)
    image[row[inside], col[inside]] = 1
    return image, int(np.count_nonzero(~inside))


def room_character(points: np.ndarray, shape: tuple[int, int] = IMAGE_SHAPE) -> tuple[np.ndarray, int]:
    """Gross shifting followed by digitization: the paper's two preprocessing steps.

    Returns the same pair as :func:`digitize`.
    """
    return digitize(gross_shift(points), shape=shape)
