"""A cell whose model did not train (test accuracy within 5 points of chance) is a training failure:
every row of the cell is marked failed with the reason, so no report, table or leaderboard averages,
ranks or draws it as an accuracy (issue 26)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from gslbench.benchmark.report import result_tables as rt
from gslbench.benchmark.report.scale import _accuracy_cell
from gslbench.benchmark.report.training_failure import (
    is_training_failure, mark_training_failures, marked_failures, training_failures,
)


def rooms(n: int) -> str:
    return json.dumps([f"room-{i}" for i in range(n)])


@pytest.mark.parametrize("accuracy, n, failed", [
    (0.023, 235, True), (0.06, 235, False), (0.149, 10, True), (0.15, 10, False), (0.95, 10, False), (0.5, 0, False),
])
def test_the_rule_is_accuracy_within_5_points_of_chance(accuracy, n, failed):
    assert is_training_failure(accuracy, n) is failed


def frame() -> pd.DataFrame:
    from gslbench.benchmark.harness.schema import result_columns

    rows = []
    for key, acc, n in (("a", 0.023, 235), ("b", 0.40, 235)):
        for condition, a in (("test", acc), ("robustness:sonar=0.3", acc / 2)):
            rows.append({**dict.fromkeys(result_columns()), "cell_key": key, "condition": condition, "status": "ok",
                         "accuracy": a, "rooms": rooms(n), "method": "m" + key, "params": "{}", "variant": "m" + key,
                         "seed": 0, "n_test": 470})
    return pd.DataFrame(rows)


def test_every_row_of_a_failed_cell_is_marked_and_the_others_are_untouched():
    before = frame()
    marked = mark_training_failures(before)
    a, b = marked[marked["cell_key"] == "a"], marked[marked["cell_key"] == "b"]
    assert (a["status"] == "failed").all() and a["error"].str.startswith("training failure: test accuracy 2.3 %").all()
    assert (b["status"] == "ok").all() and b["error"].isna().all()
    assert (before["status"] == "ok").all(), "the rows read are not changed in place"
    assert list(marked_failures(marked)["cell_key"]) == ["a"]
    assert list(training_failures(before[before["condition"] == "test"])) == [True, False]


def test_a_table_counts_a_training_failure_as_failed_not_as_accuracy():
    unmarked = rt.by_method({"r": frame()})
    assert set(unmarked["method"]) == {"ma", "mb"}  # read as stored, the failed cell would rank with 2.3 %
    table = rt.by_method({"r": mark_training_failures(frame())})
    assert list(table["method"]) == ["mb"] and table["accuracy_pct"].iloc[0] == pytest.approx(40.0)


def test_the_scale_table_shows_the_failure_instead_of_an_accuracy():
    g = pd.DataFrame({"n": [235], "accuracy": [0.023], "training_failure": [True], "seed": [0], "n_test": [470]})
    assert _accuracy_cell(g, 235) == "training failure (2.3 %; chance 0.4 %)"
    both = pd.DataFrame({"n": [10, 10], "accuracy": [0.9, 0.12], "training_failure": [False, True], "seed": [0, 1],
                         "n_test": [20, 20]})
    assert _accuracy_cell(both, 10).endswith("(1 of 2 seeds: training failure)") and "90.0" in _accuracy_cell(both, 10)
