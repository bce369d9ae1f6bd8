"""How the report presents a data source: an optional protocol, read when a source has it.

A data source (:class:`gslbench.datasets.source.DataSource`) is its data only. A source may
also give the report its words and pictures, with any of these members (each optional; the
report falls back on the defaults below):

- ``class_noun`` (str): what one class is ("room", "digit"; default ``"class"``);
- ``gallery_title`` (str or None): the heading of the gallery section (``None``: no gallery);
- ``gallery()`` -> :class:`Gallery`: sample inputs of every class (asked only with a title);
  it may raise ``InputError`` (e.g. a rooms folder that is gone): the report prints the message;
- ``furniture_changes`` (str): the report's sentence on how the test sets' furniture is moved or
  removed (the furniture axes; default :data:`FURNITURE_CHANGES`, the polygon rooms' rule);
- ``describe_setting(table, values, sizes)`` (a class method) -> str: the report's sentence on
  the main result's data. A class method, since the report describes results whose data may
  no longer be at hand: ``table`` is the stored ``[dataset]`` table, ``values`` each result
  column's distinct values in the main-result rows, ``sizes`` e.g. ``"160 training and 180 test
  sets"``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np

#: the class noun of a source that names none
DEFAULT_NOUN = "class"
#: how the furniture axes change the test sets, for a source that does not say
FURNITURE_CHANGES = ("The models are trained on the rooms as their files give them; the test sets come from the "
                     "same rooms with each obstacle moved by a random offset of up to d metres (kept clear of walls and "
                     "other obstacles), or removed with probability p.")


@dataclass(frozen=True)
class Gallery:
    """Sample inputs of every class, for the report (e.g. each room's character).

    Attributes
    ----------
    caption : str
        The figure's caption.
    classes : list of str
        Column titles, class order.
    rows : list of (str, ndarray of shape (n_classes, H, W))
        One row of images per label (e.g. "no corruption", "train", "test").
    origin : {"upper", "lower"}
        Where an image's row 0 is drawn (matplotlib's ``imshow`` origin).
    extent : (left, right, bottom, top) or None
        What an image spans (e.g. metres), or ``None`` for pixels.
    """

    caption: str
    classes: list[str]
    rows: list[tuple[str, np.ndarray]]
    origin: str = "upper"
    extent: tuple[float, float, float, float] | None = None


@runtime_checkable
class Presentation(Protocol):
    """The whole protocol (module docstring); a source may have any part of it."""

    class_noun: str
    gallery_title: str | None

    def gallery(self) -> Gallery:
        """Sample inputs of every class."""

    @classmethod
    def describe_setting(cls, table: Mapping[str, Any], values: Mapping[str, list[Any]], sizes: str) -> str:
        """The report's sentence on the main result's data."""


def class_noun(source: Any) -> str:
    """What one class of ``source`` (a source or its class) is, for the report."""
    return str(getattr(source, "class_noun", DEFAULT_NOUN))


def furniture_changes(source: Any) -> str:
    """``source``'s sentence on how its furniture axes change the test sets."""
    return str(getattr(source, "furniture_changes", FURNITURE_CHANGES))


def gallery_title(source: Any) -> str | None:
    """The heading of ``source``'s gallery section, or ``None`` (no gallery)."""
    return getattr(source, "gallery_title", None)


def describe_setting(source: Any, table: Mapping[str, Any], values: Mapping[str, list[Any]], sizes: str) -> str:
    """``source``'s sentence on the main result's data, or a plain one if it gives none."""
    describe = getattr(source, "describe_setting", None)
    if describe is None:
        name = getattr(source, "name", "?")
        return f'The main result (condition `test`): [dataset] source = "{name}" ({sizes} per seed).'
    return describe(table, values, sizes)
