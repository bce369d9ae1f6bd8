"""Search spaces (issue 26): every built-in method declares one, inside its constraints, and
``outside_constraints`` names each way a declaration can leave them."""

from __future__ import annotations

from importlib.metadata import distribution

import pytest

from gslbench.methods.base import load_method, method_parameters
from gslbench.methods.constraints import Boolean, Integer, ListOf, Options, Real
from gslbench.methods.search_space import Choice, FloatRange, IntRange, contains, defaults_outside, outside_constraints

BUILTIN = tuple(sorted(ep.name for ep in distribution("gslbench").entry_points if ep.group == "gslbench.methods"))


@pytest.mark.parametrize("name", BUILTIN)
def test_every_builtin_method_declares_a_space_inside_its_constraints(name):
    cls = load_method(name)
    assert cls.search_space, f"{name} declares no search_space"
    assert set(cls.search_space) <= set(method_parameters(cls))
    assert outside_constraints(cls.search_space, cls.parameter_constraints) == []
    assert defaults_outside(cls.search_space, method_parameters(cls)) == [], "trial 0 of a tuning study is the default"


def test_the_kohonen_searches_the_fine_shift_rotations():
    space = load_method("kohonen").search_space["shift_rotations_deg"]
    assert () in space.choices and any(len(c) > 0 for c in space.choices)


CONSTRAINTS = {"n": [Integer(1)], "rate": [Real(0, 1, closed="neither")], "flag": [Boolean()],
               "kind": [Options("a", "b")], "pair": [ListOf(Integer(1), length=2)], "either": [Real(0, 1), Real(2, 3)]}


@pytest.mark.parametrize("space, why", [
    ({"m": IntRange(1, 3)}, "m: not a parameter"),
    ({"n": (1, 3)}, "is not an IntRange, FloatRange or Choice"),
    ({"n": IntRange(0, 3)}, "n: IntRange(low=0, high=3, log=False) is not inside"),
    ({"n": IntRange(5, 3)}, "not inside"),
    ({"rate": FloatRange(0.0, 0.5)}, "rate:"),  # 0 is excluded
    ({"rate": FloatRange(0.0, 0.5, log=True)}, "rate:"),
    ({"flag": Choice(True, 1)}, "flag:"),
    ({"kind": Choice("a", "c")}, "kind:"),
    ({"kind": Choice()}, "kind:"),
    ({"pair": Choice((1, 2), (1, 2, 3))}, "pair:"),
    ({"either": FloatRange(0.5, 2.5)}, "either:"),  # each end inside a different interval
])
def test_a_space_outside_its_constraints_is_named(space, why):
    (bad,) = outside_constraints(space, CONSTRAINTS)
    assert why in bad


def test_a_space_inside_its_constraints_passes():
    space = {"n": IntRange(1, 50, log=True), "rate": FloatRange(0.01, 0.99), "flag": Choice(False, True),
             "kind": Choice("a", "b"), "pair": Choice((1, 2), (4, 4)), "either": FloatRange(2.0, 3.0)}
    assert outside_constraints(space, CONSTRAINTS) == []


@pytest.mark.parametrize("dim, value, inside", [
    (IntRange(1, 10), 3, True), (IntRange(1, 10), 11, False), (IntRange(1, 10), 3.0, False), (IntRange(0, 1), True, False),
    (FloatRange(0.0, 1.0), 1, True), (FloatRange(0.0, 1.0), 1.5, False), (FloatRange(0.0, 1.0), None, False),
    (Choice((6, 6), (8, 8)), [8, 8], True), (Choice((6, 6), (8, 8)), (7, 7), False),
    (Choice(False, True), 0, False), (Choice(0, 32), False, False), (Choice((), (-10.0, 10.0)), (), True),
])
def test_a_dimension_contains_exactly_its_values(dim, value, inside):
    assert contains(dim, value) is inside


def test_a_default_outside_the_space_is_named():
    (bad,) = defaults_outside({"n": IntRange(5, 10), "kind": Choice("a", "b")}, {"n": 3, "kind": "a"})
    assert bad.startswith("n: the default 3 is not in")
