"""Plane geometry helpers against hand-computed answers."""

from __future__ import annotations

import numpy as np
import pytest

from gslbench.datasets.simulator.geometry import (
    point_segment_distance, points_in_polygon, polygon_edges, segment_intersections, self_intersection, signed_area,
)

SQUARE = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
L_SHAPE = np.array([[0, 0], [4, 0], [4, 2], [2, 2], [2, 4], [0, 4]], dtype=float)


def test_edges_and_area():
    e = polygon_edges(SQUARE)
    assert e.shape == (4, 4)
    np.testing.assert_array_equal(e[-1], [0, 2, 0, 0])
    assert signed_area(SQUARE) == pytest.approx(4.0)
    assert signed_area(SQUARE[::-1]) == pytest.approx(-4.0)
    assert signed_area(L_SHAPE) == pytest.approx(12.0)


def test_self_intersection_found_and_located():
    bowtie = np.array([[0, 0], [2, 2], [2, 0], [0, 2]], dtype=float)
    assert self_intersection(bowtie) == pytest.approx((1.0, 1.0))
    assert self_intersection(SQUARE) is None
    assert self_intersection(L_SHAPE) is None
    spike = np.array([[0, 0], [2, 0], [1, 0], [1, 1]], dtype=float)  # folds back on itself
    assert self_intersection(spike) is not None


def test_points_in_polygon_concave():
    pts = np.array([[1, 1], [3, 1], [3, 3], [1, 3], [5, 5], [-1, 1]], dtype=float)
    np.testing.assert_array_equal(points_in_polygon(pts, L_SHAPE), [True, True, False, True, False, False])


def test_point_segment_distance_against_brute_force():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-3, 3, (50, 2))
    segs = rng.uniform(-3, 3, (7, 4))
    d = point_segment_distance(pts, segs)
    for i, p in enumerate(pts):
        for j, s in enumerate(segs):
            t = np.linspace(0, 1, 20001)[:, None]
            brute = np.hypot(*(s[:2] + t * (s[2:] - s[:2]) - p).T).min()
            assert d[i, j] == pytest.approx(brute, abs=1e-3)


def test_segment_intersections_cross_touch_parallel_collinear():
    a = np.array([[0, 0, 2, 2]], dtype=float)
    b = np.array([[0, 2, 2, 0], [2, 2, 3, 5], [0, 1, 2, 3], [1, 1, 3, 3], [3, 3, 4, 4]], dtype=float)
    hit, point = segment_intersections(a, b)
    np.testing.assert_array_equal(hit[0], [True, True, False, True, False])
    np.testing.assert_allclose(point[0, 0], [1, 1])
    np.testing.assert_allclose(point[0, 1], [2, 2])
