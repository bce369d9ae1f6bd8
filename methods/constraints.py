"""Parameter constraints, declared once per method and read by one validator.

In the spirit of scikit-learn's ``_parameter_constraints``: a method class declares
``parameter_constraints``, a mapping from each constructor parameter to a list of constraints;
a value is valid if any one of them accepts it. :func:`validate_params` checks an estimator's
stored parameters against the table and raises :class:`~gslbench.datasets.errors.InputError`
naming the first invalid one, its value and what it must be::

    parameter_constraints = {
        "features": [Integer(1), ListOf(Integer(1))],   # an int, or one per region
        "patience": [None, Integer(1)],                    # None is a constraint too
        "loss": [Options("squared", "cross_entropy")],
    }

gives ``patience = 0: must be None or an integer >= 1``. Constraints that tie several
parameters together (an overlap smaller than the patch, ...) stay in the method's own
``check_params``, after the table.

This module imports nothing heavy: ``gslbench methods`` prints the tables without loading any
method's numerical dependencies.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from gslbench.datasets.errors import InputError

_NUMBER_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")


def _count(n: int) -> str:
    return _NUMBER_WORDS[n] if 0 <= n < len(_NUMBER_WORDS) else str(n)


def _bound(value: float) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _range_text(low: float | None, high: float | None, closed: str) -> str:
    """``>= 1``, ``> 0``, ``<= 5`` or ``in [0, 1)`` ('' if unbounded)."""
    left, right = closed in ("both", "left"), closed in ("both", "right")
    if low is not None and high is not None:
        return f"in {'[' if left else '('}{_bound(low)}, {_bound(high)}{']' if right else ')'}"
    if low is not None:
        return f"{'>=' if left else '>'} {_bound(low)}"
    if high is not None:
        return f"{'<=' if right else '<'} {_bound(high)}"
    return ""


def _in_range(value: float, low: float | None, high: float | None, closed: str) -> bool:
    left, right = closed in ("both", "left"), closed in ("both", "right")
    if low is not None and not (value >= low if left else value > low):
        return False
    return high is None or (value <= high if right else value < high)


class Constraint:
    """One accepted kind of value: :meth:`accepts` and a readable :meth:`describe`."""

    def accepts(self, value: Any) -> bool:
        """True if ``value`` satisfies this constraint."""
        raise NotImplementedError

    def describe(self, plural: bool = False) -> str:
        """What the constraint accepts, as a noun phrase ("an integer >= 1", or "integers >= 1")."""
        raise NotImplementedError


@dataclass(frozen=True)
class Integer(Constraint):
    """A Python or numpy integer (not a boolean) in ``[low, high]`` (``None``: unbounded)."""

    low: int | None = None
    high: int | None = None

    def accepts(self, value: Any) -> bool:
        return (isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))
                and _in_range(int(value), self.low, self.high, "both"))

    def describe(self, plural: bool = False) -> str:
        text = "integers" if plural else "an integer"
        bounds = _range_text(self.low, self.high, "both")
        return f"{text} {bounds}" if bounds else text


@dataclass(frozen=True)
class Real(Constraint):
    """A finite real number (an integer too, not a boolean) within the bounds.

    ``closed`` says which bounds belong to the range: "both", "left", "right" or "neither".
    NaN and infinities are never accepted.
    """

    low: float | None = None
    high: float | None = None
    closed: str = "both"

    def accepts(self, value: Any) -> bool:
        return (isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
                and math.isfinite(float(value)) and _in_range(float(value), self.low, self.high, self.closed))

    def describe(self, plural: bool = False) -> str:
        text = "numbers" if plural else "a number"
        bounds = _range_text(self.low, self.high, self.closed)
        return f"{text} {bounds}" if bounds else text


@dataclass(frozen=True)
class Boolean(Constraint):
    """``True`` or ``False`` (Python or numpy booleans; not 0 or 1)."""

    def accepts(self, value: Any) -> bool:
        return isinstance(value, (bool, np.bool_))

    def describe(self, plural: bool = False) -> str:
        return "true or false" if not plural else "booleans"


class Options(Constraint):
    """One of a fixed set of values (strings, usually)."""

    def __init__(self, *choices: Any) -> None:
        self.choices = tuple(choices)

    def accepts(self, value: Any) -> bool:
        return isinstance(value, type(self.choices[0])) and value in self.choices

    def describe(self, plural: bool = False) -> str:
        return ("each " if plural else "") + "one of " + ", ".join(repr(c) for c in self.choices)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Options) and other.choices == self.choices

    def __hash__(self) -> int:
        return hash(self.choices)

    def __repr__(self) -> str:
        return f"Options{self.choices!r}"


@dataclass(frozen=True)
class ListOf(Constraint):
    """A tuple or list whose every item satisfies ``item``.

    Attributes
    ----------
    item : Constraint
    length : int, (int, int) or None
        Exactly this many items, between the pair's bounds, or any number (``None``).
    names : tuple of str
        What the items mean, in order (printed after the description: "(rows, cols)").
    min_length : int
        Fewest items when ``length`` is None.
    """

    item: Constraint
    length: int | tuple[int, int] | None = None
    names: tuple[str, ...] = ()
    min_length: int = 0

    def _length_ok(self, n: int) -> bool:
        if self.length is None:
            return n >= self.min_length
        if isinstance(self.length, int):
            return n == self.length
        return self.length[0] <= n <= self.length[1]

    def accepts(self, value: Any) -> bool:
        return (isinstance(value, (tuple, list)) and self._length_ok(len(value))
                and all(self.item.accepts(v) for v in value))

    def describe(self, plural: bool = False) -> str:
        items = self.item.describe(plural=True)
        if isinstance(self.length, int):
            text = f"{_count(self.length)} {items}"
            if plural:
                text = f"lists of {text}"
        elif self.length is not None:
            text = f"{_count(self.length[0])} to {_count(self.length[1])} {items}"
            if self.length[1] == self.length[0] + 1:
                text = f"{_count(self.length[0])} or {_count(self.length[1])} {items}"
            if plural:
                text = f"lists of {text}"
        else:
            size = "non-empty " if self.min_length == 1 else ""
            text = f"{'' if plural else 'a '}{size}list{'s' if plural else ''} of {items}"
            if self.min_length > 1:
                text += f" (at least {self.min_length})"
        return text + (f" ({', '.join(self.names)})" if self.names else "")


@dataclass(frozen=True)
class InstanceOf(Constraint):
    """An instance of a class (e.g. ``numpy.random.RandomState``)."""

    cls: type
    name: str = ""

    def accepts(self, value: Any) -> bool:
        return isinstance(value, self.cls)

    def describe(self, plural: bool = False) -> str:
        name = self.name or self.cls.__name__
        return f"{name} instances" if plural else f"a {name}"


class _NoneConstraint(Constraint):
    """``None`` (written as ``None`` in a table)."""

    def accepts(self, value: Any) -> bool:
        return value is None

    def describe(self, plural: bool = False) -> str:
        return "None"

    def __repr__(self) -> str:
        return "None"


#: the seeds the harness passes (``numpy.random.RandomState`` accepts 0 .. 2**32 - 1), a RandomState, or None
RANDOM_STATE = (Integer(0, 2**32 - 1), InstanceOf(np.random.RandomState, "numpy RandomState"), None)


def as_constraint(spec: Constraint | None) -> Constraint:
    """A table entry as a :class:`Constraint` (``None`` in a table means the value ``None``)."""
    if spec is None:
        return _NoneConstraint()
    if not isinstance(spec, Constraint):
        raise TypeError(f"{spec!r} is not a parameter constraint (gslbench.methods.constraints)")
    return spec


def describe(constraints: Any) -> str:
    """What a parameter must be: its constraints' descriptions joined by "or" (None first)."""
    parts = [as_constraint(c) for c in constraints]
    parts.sort(key=lambda c: not isinstance(c, _NoneConstraint))
    texts = [c.describe() for c in parts]
    return texts[0] if len(texts) == 1 else ", ".join(texts[:-1]) + " or " + texts[-1]


def invalid_message(name: str, value: Any, constraints: Any) -> str | None:
    """``"name = value: must be ..."`` if no constraint accepts ``value``, else ``None``."""
    if any(as_constraint(c).accepts(value) for c in constraints):
        return None
    return f"{name} = {value!r}: must be {describe(constraints)}"


def validate_params(params: Mapping[str, Any], table: Mapping[str, Any]) -> None:
    """Check ``params`` against a constraints table, in the table's order.

    Parameters
    ----------
    params : mapping
        Parameter values by name (``estimator.get_params(deep=False)``); names the table does
        not list are not checked.
    table : mapping
        ``{name: [constraint, ...]}`` (a method's ``parameter_constraints``).

    Raises
    ------
    InputError
        Naming the first invalid parameter, its value and what it must be.
    """
    for name, constraints in table.items():
        if name in params:
            message = invalid_message(name, params[name], constraints)
            if message is not None:
                raise InputError(message)
