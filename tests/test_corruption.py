"""The 6-sigma Gaussian corruption and its counter-based random streams."""

from __future__ import annotations

import numpy as np
import pytest

from gslbench.datasets.simulator.corruption import N_STREAMS, six_sigma, six_sigma_array, stream_keys, stream_uniform, stream_z


def test_six_sigma_errors_are_bounded_gaussian():
    c = 0.15
    e = six_sigma_array(c, stream_keys(0, 0, 0, 0)[0], 0, 100_000)
    assert e.min() >= -c and e.max() <= c
    assert e.min() < -0.9 * c and e.max() > 0.9 * c  # the tails are reached
    # sigma = C / 3 (times 0.9866 for the truncation at 3 sigma)
    assert np.std(e) == pytest.approx(0.9866 * c / 3, rel=0.02)
    # Gaussian-like, not uniform: 68.3 % within one sigma (uniform on [-C, C]: 33.3 %)
    assert np.mean(np.abs(e) <= c / 3) == pytest.approx(0.6827 / 0.9973, abs=0.01)
    assert abs(np.mean(e)) < 0.01 * c


def test_zero_range_means_no_error():
    assert six_sigma(0.0, np.uint64(5), 17) == 0.0


def test_draws_are_indexed_and_paired_across_ranges():
    key = stream_keys(3, 1, 2, 7)[1]
    assert stream_z(key, 11) == stream_z(key, 11)
    # the same draw at two corruption levels is the same z scaled: robustness curves are paired
    assert six_sigma(0.3, key, 11) == pytest.approx(2 * six_sigma(0.15, key, 11))
    np.testing.assert_allclose(six_sigma_array(0.2, key, 5, 3), [six_sigma(0.2, key, i) for i in (5, 6, 7)])


def test_streams_differ_by_set_and_by_kind():
    keys = stream_keys(0, 0, 0, 0)
    assert keys.dtype == np.uint64 and keys.shape == (N_STREAMS,) and len(set(keys.tolist())) == N_STREAMS
    assert not np.array_equal(keys, stream_keys(0, 0, 0, 1))
    assert not np.array_equal(keys, stream_keys(0, 1, 0, 0))
    assert not np.array_equal(keys, stream_keys(1, 0, 0, 0))
    np.testing.assert_array_equal(keys, stream_keys(0, 0, 0, 0))


def test_uniforms_are_uniform_and_uncorrelated():
    key = stream_keys(9, 0, 0, 0)[0]
    u = np.array([stream_uniform(key, i) for i in range(50_000)])
    assert 0 < u.min() and u.max() < 1
    hist, _ = np.histogram(u, bins=10, range=(0, 1))
    assert np.all(np.abs(hist / len(u) - 0.1) < 0.01)
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.02
