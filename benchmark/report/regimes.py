"""Information regimes (issue 16): methods that know the floor plan are an upper reference, kept
apart from the methods that only see the robot's own runs in every table, ranking and front."""

from __future__ import annotations

import pandas as pd

from gslbench.datasets.registry import load_registered
from gslbench.methods.base import method_entry_points


def _declared(method: str, attribute: str, default: object) -> object:
    """A class attribute of a registered method, its class imported without its runtime imports (unloadable: ``default``)."""
    try:
        return getattr(load_registered(method_entry_points(), method, "method", "methods"), attribute, default)
    except Exception:  # noqa: BLE001 -- a method missing here is reported as missing elsewhere
        return default


def knows_floor_plan(method: str) -> bool:
    """Whether a method declares it knows the floor plan (``knows``; unloadable: no)."""
    return "floor_plan" in _declared(method, "knows", frozenset())


def with_floor_plan(table: pd.DataFrame) -> pd.Series:
    """Which rows of a table with a ``method`` column belong to methods that know the floor plan (each method looked up once)."""
    if not len(table):
        return pd.Series(dtype=bool, index=table.index)
    return table["method"].map({m: knows_floor_plan(m) for m in table["method"].unique()}).astype(bool)


def reads_tours(method: str) -> bool:
    """Whether a method declares it reads a run's tour (``reads_tours``, issue 23; unloadable: no)."""
    return bool(_declared(method, "reads_tours", False))
