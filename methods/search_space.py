"""Search spaces: the ranges a tuning study searches, declared once per method.

A method class declares ``search_space`` beside ``parameter_constraints``: a mapping from some
of its constructor parameters to one :class:`IntRange`, :class:`FloatRange` or :class:`Choice`::

    search_space = {
        "max_epochs": IntRange(50, 500, log=True),
        "kappa": FloatRange(0.003, 0.3, log=True),
        "loss": Choice("squared", "cross_entropy"),
    }

A parameter left out is not searched (it keeps its default, or the config's value). The
declaration must lie inside the constraints: :func:`outside_constraints` names what does not
(``check_method``'s ``search space`` check). Plugins may declare one; an empty space (the
default) means a tuning study has nothing to search for the method.

This module imports nothing heavy (no Optuna): ``gslbench tune``
(:mod:`gslbench.benchmark.tuning.space`) turns a space into the sampler's distributions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from gslbench.methods.constraints import as_constraint


@dataclass(frozen=True)
class _Range:
    """Numbers from ``low`` to ``high`` (both included), on a log scale if ``log``."""

    low: float
    high: float
    log: bool = False

    def corners(self) -> tuple[float, ...]:
        """The values that bound the range (a range lies inside an interval if its corners do)."""
        return (self.low, self.high)


@dataclass(frozen=True)
class IntRange(_Range):
    """Integers from ``low`` to ``high`` (both included), on a log scale if ``log``."""

    low: int
    high: int


@dataclass(frozen=True)
class FloatRange(_Range):
    """Real numbers from ``low`` to ``high`` (both included), on a log scale if ``log``."""


class Choice:
    """One of a fixed list of values (numbers, strings, booleans, or tuples of numbers)."""

    def __init__(self, *choices: Any) -> None:
        self.choices = tuple(choices)

    def corners(self) -> tuple[Any, ...]:
        """Every choice."""
        return self.choices

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Choice) and other.choices == self.choices

    def __hash__(self) -> int:
        return hash(self.choices)

    def __repr__(self) -> str:
        return f"Choice{self.choices!r}"


Dimension = IntRange | FloatRange | Choice


def _inside(dim: Dimension, constraints: Any) -> bool:
    """Whether one constraint accepts every corner of ``dim`` (a range: then all of it, since
    the constraints' accepted numbers are intervals)."""
    parts = [as_constraint(c) for c in constraints]
    if isinstance(dim, Choice):
        return bool(dim.choices) and all(any(c.accepts(v) for c in parts) for v in dim.choices)
    if dim.low > dim.high or (dim.log and dim.low <= 0):
        return False
    return any(all(c.accepts(v) for v in dim.corners()) for c in parts)


def as_config_value(value: Any) -> Any:
    """``value`` with lists as tuples (a config's arrays are tuples; a default may be either)."""
    return tuple(as_config_value(v) for v in value) if isinstance(value, (list, tuple)) else value


def contains(dim: Dimension, value: Any) -> bool:
    """Whether ``value`` is one of the dimension's values (a bool is never a number here)."""
    if isinstance(dim, Choice):
        value = as_config_value(value)
        return any(type(c) is type(value) and c == value for c in map(as_config_value, dim.choices))
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (isinstance(dim, IntRange) and not isinstance(value, int)):
        return False
    return dim.low <= value <= dim.high


def defaults_outside(space: Mapping[str, Any], defaults: Mapping[str, Any]) -> list[str]:
    """``"name: why"`` for each searched parameter whose default the space does not contain.

    A tuning study's trial 0 is the method's default (:mod:`gslbench.benchmark.tuning.study`), so
    a declared space must contain every default it searches (``check_method``'s ``search space``
    check).
    """
    return [f"{name}: the default {defaults.get(name)!r} is not in {dim!r}"
            for name, dim in space.items() if isinstance(dim, (IntRange, FloatRange, Choice)) and not contains(dim, defaults.get(name))]


def outside_constraints(space: Mapping[str, Any], constraints: Mapping[str, Any]) -> list[str]:
    """The parameters of ``space`` that no constraint fully accepts (empty: the space is valid).

    Parameters
    ----------
    space : mapping
        A method's ``search_space``.
    constraints : mapping
        Its ``parameter_constraints``.

    Returns
    -------
    list of str
        ``"name: why"`` for each bad entry: not a constructor parameter, not a dimension, an
        empty or reversed range, a log range reaching 0, or values the constraints reject.
    """
    bad = []
    for name, dim in space.items():
        if name not in constraints:
            bad.append(f"{name}: not a parameter of the method's parameter_constraints")
        elif not isinstance(dim, (IntRange, FloatRange, Choice)):
            bad.append(f"{name}: {dim!r} is not an IntRange, FloatRange or Choice (gslbench.methods.search_space)")
        elif not _inside(dim, constraints[name]):
            bad.append(f"{name}: {dim!r} is not inside its constraints")
    return bad
