"""Information regimes (issue 16): methods that know the floor plan are an upper reference, kept
apart from the methods that only see the robot's own runs in every table, ranking and front."""

from __future__ import annotations

import pandas as pd

from gslbench.methods.base import load_method


def knows_floor_plan(method: str) -> bool:
    """Whether a method declares it knows the floor plan (``knows``; unloadable: no)."""
    try:
        return "floor_plan" in getattr(load_method(method), "knows", frozenset())
    except Exception:  # noqa: BLE001 -- a method missing here is reported as missing elsewhere
        return False


def with_floor_plan(table: pd.DataFrame) -> pd.Series:
    """Which rows of a table with a ``method`` column belong to methods that know the floor plan."""
    return table["method"].map(knows_floor_plan).astype(bool) if len(table) else pd.Series(dtype=bool, index=table.index)


def reads_tours(method: str) -> bool:
    """Whether a method declares it reads a run's tour (``reads_tours``, issue 23; unloadable: no)."""
    try:
        return bool(getattr(load_method(method), "reads_tours", False))
    except Exception:  # noqa: BLE001 -- a method missing here is reported as missing elsewhere
        return False
