"""The robustness axes: one registry read by the config, the runner, the report and the schema.

A robustness axis is a test-time change a data source can make to its test sets while the
trained model stays the same (``[robustness]`` in a config: one axis varied at a time). Each
axis has a name (the config key and the condition name ``robustness:<axis>=<value>``), the
results column that records its value, a range, and words for the report. Which sources support
an axis is each source's :attr:`gslbench.datasets.source.DataSource.axes`
(:func:`gslbench.datasets.source.sources_supporting` lists them).

To add an axis: add an :class:`Axis` to :data:`AXES` and support it in a source's
``at_condition``; the config, runner, schema and report pick it up from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from gslbench.datasets.errors import InputError


@dataclass(frozen=True)
class Axis:
    """One robustness axis.

    Attributes
    ----------
    name : str
        Config key under ``[robustness]`` and the condition name's axis.
    column : str
        The ``results`` column that holds a row's value on this axis (REAL).
    changes : str
        What the axis changes in the test sets (for docs and ``--help``-like listings).
    label : str
        Axis label with its unit (figures).
    words : str
        How a sentence names the axis (report findings).
    unit : str
        Written after a value (``"°"``, ``" m"``, ``""``).
    low, high : float
        The allowed range of a value.
    corruption : bool
        A sensing/motion corruption axis: set to 0 in the ``robustness:none=0`` condition (no
        corruption at all), and always listed in a config's robustness dict (key stability).
    default : float
        The value of rows that do not record the axis (databases written before it existed).
    """

    name: str
    column: str
    changes: str
    label: str
    words: str
    unit: str
    low: float
    high: float
    corruption: bool = False
    default: float = 0.0

    def check(self, value: Any, where: str) -> float:
        """``value`` as a float, or one-line :class:`InputError` naming ``where`` and the range."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not self.low <= value <= self.high:
            raise InputError(f"{where}.{self.name} = {value!r}: must be a number in [{self.low:g}, {self.high:g}]")
        return float(value)


#: Every robustness axis, in the order conditions and report panels follow.
AXES: dict[str, Axis] = {a.name: a for a in (
    # §2.2.1-2.2.2: the paper's three 6-sigma corruptions of the test sets
    Axis("sonar", "test_sonar", "test sets' sonar range corruption C_s (R_sens = R_calc (1 + e), |e| <= C_s)",
         "sonar corruption C_s (fraction of range)", "sonar corruption", "", 0.0, 1.0, corruption=True),
    Axis("rotation_deg", "test_rotation_deg", "test sets' heading error per turn C_r (degrees)",
         "rotation corruption C_r (degrees per turn)", "rotation corruption", "°", 0.0, 180.0, corruption=True),
    Axis("translation", "test_translation", "test sets' leg length corruption C_t (fraction of leg)",
         "translation corruption C_t (fraction of leg)", "translation corruption", "", 0.0, 1.0, corruption=True),
    # §1, §5.3: the open studies
    Axis("start_heading_error_deg", "start_heading_error_deg",
         "the lost robot's initial heading belief is wrong by up to this (uniform in ±e)",
         "initial heading error (degrees, uniform in ±e)", "initial heading error", "°", 0.0, 180.0),
    Axis("furniture_shift_m", "test_furniture_shift_m", "test sets' obstacles moved by up to this many metres",
         "furniture moved by up to (metres)", "furniture moved by up to", " m", 0.0, 16.0),
    Axis("furniture_remove", "test_furniture_remove", "test sets' probability of removing each obstacle",
         "probability of removing each obstacle", "probability of removing each obstacle", "", 0.0, 1.0),
    # issue 13: real buildings' furniture (buildings source: 1 = test sets furnished from furnished.png)
    Axis("furniture_drawn", "furniture_drawn",
         "test sets furnished (1: the dataset's test furniture, furnished.png's when it has none) or not (0)",
         "drawn furniture in the test sets (0/1)", "drawn test furniture", "", 0.0, 1.0),
    # issue 13: a real Polaroid ring's faults ([dataset.sonar], gslbench.datasets.simulator.sonar.sensor_faults)
    Axis("dropout_rate", "test_dropout_rate", "test sets' probability that a reading's echo is lost (no point mapped)",
         "sonar dropout rate (lost echoes)", "sonar dropout rate", "", 0.0, 1.0),
    Axis("false_echo_rate", "test_false_echo_rate",
         "test sets' probability that a reading is a short false echo (crosstalk), uniform below its true range",
         "false echo rate (crosstalk)", "false echo rate", "", 0.0, 1.0),
)}

#: the axes the ``robustness:none=0`` condition sets to 0
CORRUPTION_AXES: tuple[str, ...] = tuple(name for name, a in AXES.items() if a.corruption)

#: the condition name of "no corruption at all"
NONE_CONDITION = "robustness:none=0"


def condition_name(axis: str, value: float) -> str:
    """The condition of a swept value, e.g. ``robustness:rotation_deg=36``."""
    return f"robustness:{axis}={value:g}"
