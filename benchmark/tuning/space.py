"""A method's search space (:mod:`gslbench.methods.search_space`) as Optuna distributions.

A :class:`~gslbench.methods.search_space.Choice` may hold tuples (a map shape, a list of
rotations), which Optuna's categorical distribution does not: its choices are the values' JSON
texts, decoded back (arrays as tuples, as a config gives them).
"""

from __future__ import annotations

import json
from typing import Any, Mapping

from optuna.distributions import BaseDistribution, CategoricalDistribution, FloatDistribution, IntDistribution

from gslbench.methods.search_space import Choice, FloatRange, IntRange, as_config_value


def distributions(space: Mapping[str, Any]) -> dict[str, BaseDistribution]:
    """One Optuna distribution per searched parameter, in name order."""
    out: dict[str, BaseDistribution] = {}
    for name in sorted(space):
        dim = space[name]
        if isinstance(dim, IntRange):
            out[name] = IntDistribution(dim.low, dim.high, log=dim.log)
        elif isinstance(dim, FloatRange):
            out[name] = FloatDistribution(float(dim.low), float(dim.high), log=dim.log)
        elif isinstance(dim, Choice):
            out[name] = CategoricalDistribution([json.dumps(c) for c in dim.choices])
        else:
            raise TypeError(f"{name}: {dim!r} is not a search-space dimension")
    return out


def decode(space: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A trial's sampled values as method parameters (a choice's JSON text decoded)."""
    return {name: as_config_value(json.loads(v)) if isinstance(space[name], Choice) else v for name, v in values.items()}


def encode(dim: Any, value: Any) -> Any:
    """A parameter value as its distribution holds it (a choice as its JSON text)."""
    return json.dumps(value) if isinstance(dim, Choice) else value


def describe(dim: Any) -> str:
    """The searched range in words: ``50-500 (log)``, ``one of [6, 6], [8, 8]``."""
    if isinstance(dim, Choice):
        return "one of " + ", ".join(json.dumps(c) for c in dim.choices)
    return f"{dim.low:g}-{dim.high:g}" + (" (log)" if dim.log else "")
