"""The tours' ceiling set by lookalike rooms (issue 23, ``benchmark/measure/tour_ambiguity.py``)."""

from __future__ import annotations

import numpy as np
import pytest
from shapely import affinity
from shapely.geometry import box

from building_maps import corridor_building, write_building
from gslbench.benchmark.measure.tour_ambiguity import _main, building_ceilings, tour_share, translation_lookalikes
from gslbench.datasets.buildings.spec import BuildingsSpec


def test_lookalikes_match_after_a_translation_only():
    room = box(0, 0, 4, 3)
    outlines = [room, affinity.translate(room, 10, 5), affinity.rotate(room, 90), box(0, 0, 4, 3.2), box(0, 0, 2, 2)]
    look = translation_lookalikes(outlines, 0.10)
    assert look[0] == [0, 1] and look[1] == [1, 0]
    assert look[2] == [2] and look[3] == [3] and look[4] == [4]  # turned; 0.1 m longer walls; another size
    assert translation_lookalikes(outlines, 0.25)[3] == [3, 0, 1]


def test_a_row_of_identical_rooms_is_ambiguous_unless_the_tour_passes_a_distinct_room():
    """Rooms 0, 1, 2: the same box 4 m apart in a row; room 3 a distinct one. Every room has a route
    into every other. One room of the row: a third. Two rooms of the row 4 m apart: the row shifted
    by one room explains it as well (0 -> 1 or 1 -> 2): a half. From room 3: certain."""
    look = [[0, 1, 2], [1, 0, 2], [2, 0, 1], [3]]
    before = [[b for b in range(4) if b != a] for a in range(4)]
    positions = np.array([[0.0, 0.0], [4.0, 0.0], [8.0, 0.0], [0.0, 10.0]])
    assert tour_share([1], look, before, positions, 0.25) == pytest.approx(1 / 3)
    assert tour_share([0, 1], look, before, positions, 0.25) == pytest.approx(0.5)
    assert tour_share([3, 1], look, before, positions, 0.25) == 1.0
    assert tour_share([0, 2], look, before, positions, 0.25) == 1.0  # 8 m: only 0 -> 2
    assert tour_share([0, 1], look, [[1], [0], [3], [0]], positions, 0.25) == 1.0  # no route 1 -> 2: the shift is ruled out


def test_a_building_of_three_identical_offices(tmp_path):
    folder = write_building(tmp_path / "corridor", *corridor_building())
    spec = BuildingsSpec.from_mapping({"buildings": str(folder.parent), "select": ["corridor"], "test_per_room": 3})
    ceilings = building_ceilings(spec.load()[0], spec, [0], [1, 3], [0.10], [0.5])
    n_rooms = len(spec.load()[0].rooms)
    assert ceilings[(1, 0.10, 0.5)] == pytest.approx((3 * (1 / 3) + (n_rooms - 3)) / n_rooms)  # the offices alike, the rest not
    assert ceilings[(1, 0.10, 0.5)] < ceilings[(3, 0.10, 0.5)] <= 1.0


def test_the_command_writes_its_tables_and_refuses_a_config_without_buildings(tmp_path, capsys):
    folder = write_building(tmp_path / "maps" / "corridor", *corridor_building())
    config = tmp_path / "tours.toml"
    config.write_text(f'[dataset]\nsource = "buildings"\nbuildings = "{folder.parent.name}"\nselect = ["corridor"]\n'
                      "tour_rooms = [1, 2]\ntest_per_room = 2\nseeds = [0, 1]\n\n[[method]]\nname = \"tour\"\n")
    out = tmp_path / "out"
    assert _main([str(config), "--out", str(out)]) == 0
    rows = (out / "ambiguity.csv").read_text().splitlines()
    assert rows[0] == "building,tour_rooms,outline_tolerance_m,delta_m,ceiling" and len(rows) == 1 + 2 * 2 * 2
    assert "| corridor |" in (out / "ambiguity.md").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text('[dataset]\nsource = "rooms"\n\n[[method]]\nname = "driftmatch"\n')
    capsys.readouterr()
    assert _main([str(bad), "--out", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'must be "buildings"' in err and not (tmp_path / "nothing").exists()
