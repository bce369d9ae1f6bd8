"""The report pools a source's several datasets per seed (buildings x doors) instead of keeping
one of them: robustness points and the headline's wording."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from gslbench.benchmark.report import data as rd

AXIS_DEFAULTS = {axis.column: axis.default for axis in rd.AXES.values()}


def _row(building: str, condition: str, furniture: float, accuracy: float) -> dict:
    return {**AXIS_DEFAULTS, "test_sonar": 0.15, "test_rotation_deg": 18.0, "test_translation": 0.1,
            "method": "m", "params": "{}", "variant": "m", "status": "ok", "seed": 0, "source": "buildings",
            "building": building, "doors": "closed", "test_furniture": "drawn" if furniture else "none",
            "train_sonar": 0.05, "train_rotation_deg": 9.0, "train_translation": 0.05,
            "condition": condition, "furniture_drawn": furniture, "accuracy": accuracy, "n_test": 10}


def test_robustness_points_pool_every_dataset_of_a_seed() -> None:
    rows = [_row("a", "test", 0.0, 0.9), _row("b", "test", 0.0, 0.5),
            _row("a", "robustness:furniture_drawn=1", 1.0, 0.4), _row("b", "robustness:furniture_drawn=1", 1.0, 0.2)]
    data = rd.ReportData(Path("."), pd.DataFrame(rows), pd.DataFrame(), {"dataset": {"source": "buildings"}})
    variants = pd.DataFrame([{"method": "m", "params": "{}", "variant": "m"}])
    curve = rd.robustness(data, variants)
    furniture = curve[curve["axis"] == "furniture_drawn"].set_index("x")
    assert furniture.loc[0.0, "seeds"] == 2 and abs(furniture.loc[0.0, "accuracy_pct"] - 70.0) < 1e-9
    assert furniture.loc[1.0, "seeds"] == 2 and abs(furniture.loc[1.0, "accuracy_pct"] - 30.0) < 1e-9


def test_wilson_interval_brackets_the_share_and_stays_in_bounds() -> None:
    for correct, n in [(0, 6), (3, 6), (6, 6), (17, 18)]:
        low, high = rd.wilson(correct, n)
        assert 0.0 <= low <= correct / n <= high <= 1.0
    low, high = rd.wilson(5, 6)  # the textbook value: (0.4365, 0.9699)
    assert abs(low - 0.4365) < 1e-3 and abs(high - 0.9699) < 1e-3
