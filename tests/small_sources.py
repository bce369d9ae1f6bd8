"""A small configured instance of every registered data source, for the tests that attack or check them all.

A built-in source has a small table here (a building map written by the test, so no shared
data are needed); any other registered source (a plugin) is built from its defaults
(``from_table({})``), and skipped with a message naming it when those need data that are not
here: give it a small table in :func:`small_tables`.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from building_maps import two_offices, write_building
from carmen_logs import write_log_folder
from gslbench.datasets.errors import InputError
from gslbench.datasets.source import DataSource, source_entry_points


def small_tables(folder: Path) -> dict[str, dict]:
    """A small table of each built-in source (a building written here, no shared data needed)."""
    rooms, occupancy = two_offices()
    building = write_building(folder / "maps" / "offices", rooms, occupancy, furnished=occupancy)
    logs = write_log_folder(folder / "logs" / "drive").parent
    tiny = {"train_per_room": 1, "test_per_room": 1}
    return {
        "rooms": {"rooms": "builtin", **tiny},
        "digits": {},
        # drawn test furniture (the map written above has furnished.png): every axis applies, the furniture ones too
        "buildings": {"buildings": str(building.parent), "test_furniture": "drawn", **tiny},
        "pooled": {**tiny, "part": [{"source": "rooms", "rooms": "builtin"}, {"source": "buildings", "buildings": str(building.parent),
                                                                               "per_building": False}]},
        "logs": {"logs": str(logs), "buildings": str(building.parent), "train": "log", "run_length_m": 1.0},
    }


def small_source(name: str, folder: Path) -> DataSource:
    """The registered source ``name`` at a small size (one dataset, its first part)."""
    cls = source_entry_points()[name].load()
    table = small_tables(folder).get(name)
    try:
        source = cls.from_table({} if table is None else table, folder, f"[dataset] source = {name!r}")
    except InputError as exc:
        if table is not None:
            raise
        pytest.skip(f"source {name!r}: its defaults need data that are not here ({exc}); give it a small table in "
                    "tests/small_sources.py small_tables()")
    return source.parts()[0]


def small_table(name: str, folder: Path) -> dict:
    """The small table of source ``name`` (``{}``: its defaults)."""
    return small_tables(folder).get(name, {})
