"""The scale section's arithmetic (issue 15): fitted exponents and the N where accuracy falls below 90 %."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gslbench.benchmark.report.scale import accuracy_text, crossing, exponent


def test_the_exponent_is_the_least_squares_slope_in_log_log():
    n = pd.Series([10, 30, 100, 235] * 2, dtype=float)
    assert exponent(n, 0.5 * n**2) == pytest.approx(2.0)
    assert exponent(n, pd.Series(np.full(8, 3.0))) == pytest.approx(0.0, abs=1e-12)
    noisy = 2.0 * n**1.5 * np.where(np.arange(8) < 4, 1.1, 1 / 1.1)  # symmetric noise leaves the slope
    assert exponent(n, noisy) == pytest.approx(1.5)
    assert np.isnan(exponent(pd.Series([10.0, 10.0]), pd.Series([1.0, 2.0])))  # one N: no slope
    assert exponent(n, pd.Series([0.0, *(n[1:] ** 1.0)])) == pytest.approx(1.0)  # a zero cost is left out


def test_the_crossing_is_the_first_n_below_90_percent():
    assert crossing(pd.Series([1.0, 0.95, 0.92], index=[10, 30, 100])) == "not below 90 % up to N = 100"
    assert crossing(pd.Series([0.8, 0.7], index=[10, 30])) == "below 90 % already at N = 10"
    text = crossing(pd.Series([1.0, 0.95, 0.85, 0.8], index=[10, 30, 100, 235]))
    assert text.startswith("N = 100 (between 30 and 100;")
    assert "≈ 55 by interpolation" in text  # halfway in log N between 30 and 100 (0.95 -> 0.85 crosses 0.90 halfway)


def test_one_seed_gives_a_wilson_interval_several_give_a_t_interval():
    one = pd.DataFrame({"seed": [0], "accuracy": [0.9], "n_test": [20]})
    assert accuracy_text(one) == "90.0 [70–97]"
    two = pd.DataFrame({"seed": [0, 1], "accuracy": [0.9, 0.8], "n_test": [20, 20]})
    assert accuracy_text(two).startswith("85.0 ± ")
