"""Gross shifting and digitization (paper §4.3) on hand-made clouds."""

from __future__ import annotations

import numpy as np

from gslbench.datasets.characters import IMAGE_SHAPE, SPACE_HEIGHT_M, SPACE_WIDTH_M, digitize, gross_shift, room_character

PX_W = SPACE_WIDTH_M / IMAGE_SHAPE[1]
PX_H = SPACE_HEIGHT_M / IMAGE_SHAPE[0]


def test_gross_shift_moves_minimum_to_origin():
    pts = np.array([[3.0, -2.0], [5.0, 1.0], [4.0, 0.0]])
    np.testing.assert_allclose(gross_shift(pts), [[0.0, 0.0], [2.0, 3.0], [1.0, 2.0]])


def test_gross_shift_min_x_and_min_y_come_from_different_points():
    pts = np.array([[-1.0, 5.0], [2.0, 3.0]])
    np.testing.assert_allclose(gross_shift(pts), [[0.0, 2.0], [3.0, 0.0]])


def test_single_outlier_shifts_the_whole_character():
    """§4.3: one outlier to the west moves every other point east by as much."""
    square = np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]])
    with_outlier = np.vstack([square, [[-1.0, 2.0]]])
    np.testing.assert_allclose(gross_shift(with_outlier)[:4], gross_shift(square) + [2.0, 0.0])


def test_empty_cloud():
    assert gross_shift(np.empty((0, 2))).shape == (0, 2)
    image, dropped = digitize(np.empty((0, 2)))
    assert image.shape == IMAGE_SHAPE and image.sum() == 0 and dropped == 0


def test_digitize_pixel_geometry_row_zero_is_south():
    pts = np.array([[0.0, 0.0], [PX_W * 1.5, PX_H * 0.5], [SPACE_WIDTH_M - 1e-9, SPACE_HEIGHT_M - 1e-9], [0.1, PX_H * 2.2]])
    image, dropped = digitize(pts)
    assert dropped == 0 and image.dtype == np.uint8
    expected = np.zeros(IMAGE_SHAPE, dtype=np.uint8)
    expected[0, 0] = expected[0, 1] = expected[28, 28] = expected[2, 0] = 1
    np.testing.assert_array_equal(image, expected)


def test_digitize_is_binary_and_drops_points_outside():
    pts = np.array([[1.0, 1.0], [1.01, 1.01], [1.02, 1.0], [-0.1, 1.0], [16.0, 1.0], [1.0, 12.8], [20.0, 30.0]])
    image, dropped = digitize(pts)
    assert image.max() == 1 and image.sum() == 1
    assert dropped == 4


def test_room_character_of_a_far_away_room():
    """Gross shifting makes the character independent of where the room lies in the plane."""
    rng = np.random.default_rng(0)
    cloud = rng.uniform([0, 0], [8, 6], size=(300, 2))
    a, _ = room_character(cloud)
    b, _ = room_character(cloud + [1000.0, -250.0])
    np.testing.assert_array_equal(a, b)
    # a 9 m outlier to the west pushes the room 9 m east: points beyond 16 m are dropped
    c, dropped = room_character(np.vstack([cloud, [[-9.0, 3.0]]]))
    assert dropped > 0 and c[:, 0].sum() == 1  # column 0 holds only the outlier
