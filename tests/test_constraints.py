"""The parameter constraints and their one validator (``gslbench.methods.constraints``)."""

from __future__ import annotations

import numpy as np
import pytest

from gslbench.datasets.errors import InputError
from gslbench.methods.constraints import (
    RANDOM_STATE, Boolean, InstanceOf, Integer, ListOf, Options, Real, describe, invalid_message, validate_params,
)


@pytest.mark.parametrize("constraint, good, bad", [
    (Integer(1), [1, 7, np.int64(3)], [0, -2, 1.0, True, "1", None]),
    (Integer(0, 3), [0, 3], [-1, 4]),
    (Real(0, closed="neither"), [1e-9, 2, 0.5], [0, 0.0, -1.0, float("inf"), float("nan"), True, "1"]),
    (Real(0, 1, closed="left"), [0, 0.999], [1, 1.0, -0.1]),
    (Real(-180, 180), [-180, 180.0], [180.5]),
    (Boolean(), [True, False, np.bool_(True)], [0, 1, "true", None]),
    (Options("pca", "random"), ["pca", "random"], ["grid", 1, None]),
    (ListOf(Integer(1), length=2), [(8, 8), [1, 2]], [(8,), (8, 8, 8), (0, 8), 8, "88"]),
    (ListOf(Integer(1), length=(1, 2)), [(5,), [5, 5]], [(), (5, 5, 5)]),
    (ListOf(Real(-180, 180)), [(), [-5.0, 5.0]], [(200,), 5.0]),
    (ListOf(Integer(0), min_length=1), [(0,)], [()]),
    (InstanceOf(np.random.RandomState), [np.random.RandomState(0)], [0]),
])
def test_each_constraint_accepts_and_refuses(constraint, good, bad):
    assert all(constraint.accepts(v) for v in good), good
    assert not any(constraint.accepts(v) for v in bad), bad


@pytest.mark.parametrize("constraints, text", [
    ([Integer(1)], "an integer >= 1"),
    ([None, Integer(1)], "None or an integer >= 1"),
    ([Real(0, closed="neither")], "a number > 0"),
    ([Real(0, 1, closed="neither")], "a number in (0, 1)"),
    ([Real(0, 1, closed="left")], "a number in [0, 1)"),
    ([ListOf(Integer(1), length=2, names=("rows", "cols"))], "two integers >= 1 (rows, cols)"),
    ([Integer(1), ListOf(Integer(1), length=(1, 2))], "an integer >= 1 or one or two integers >= 1"),
    ([ListOf(Real(-180, 180))], "a list of numbers in [-180, 180]"),
    ([Options("pca", "random")], "one of 'pca', 'random'"),
    ([Boolean()], "true or false"),
    (list(RANDOM_STATE), "None, an integer in [0, 4294967295] or a numpy RandomState"),
])
def test_descriptions_read_as_today(constraints, text):
    assert describe(constraints) == text


def test_the_validator_names_the_first_invalid_parameter_in_table_order():
    table = {"a": [Integer(1)], "b": [None, Real(0)], "c": [Options("x", "y")]}
    validate_params({"a": 1, "b": None, "c": "x", "not_in_table": object()}, table)
    with pytest.raises(InputError) as exc:
        validate_params({"c": "z", "b": -1.0, "a": 1}, table)
    assert str(exc.value) == "b = -1.0: must be None or a number >= 0"
    assert invalid_message("c", "z", table["c"]) == "c = 'z': must be one of 'x', 'y'"
    assert invalid_message("c", "x", table["c"]) is None


def test_a_table_entry_that_is_not_a_constraint_is_refused():
    with pytest.raises(TypeError, match="not a parameter constraint"):
        validate_params({"a": 1}, {"a": [int]})
