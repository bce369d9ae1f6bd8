"""Type checks shared by the methods' parameter validation (``invalid_reason`` and ``fit``)."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np


def is_int(value: Any) -> bool:
    """True for Python and numpy integers, False for booleans (``True`` is no feature count)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def is_number(value: Any) -> bool:
    """True for real numbers (Python or numpy), False for booleans."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
