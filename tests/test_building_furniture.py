"""Buildings as test conditions (issue 24): test_doors, drawn furniture moved or removed, generated furniture."""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import numpy as np
import pytest
from building_maps import px, two_offices, write_building
from scipy.ndimage import distance_transform_edt

from gslbench.benchmark.cli.main import main
from gslbench.benchmark.harness.config import load_config
from gslbench.benchmark.harness.matrix import expand
from gslbench.datasets.buildings.building import load_building
from gslbench.datasets.buildings.furnish import (
    DOOR_CLEARANCE_M, _parts, drawn_objects, furnished_building, generated_objects,
)
from gslbench.datasets.buildings.generate import generate_buildings
from gslbench.datasets.buildings.source import BuildingsSource
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.cspace import CELL_M

ROOT = Path(__file__).resolve().parents[1]
WILLOW = ROOT / ".." / "shared" / "slam-maps" / "willow"


def _spec(folder: Path, **changes) -> BuildingsSpec:
    return BuildingsSpec.from_mapping({"buildings": str(folder), "train_per_room": 2, "test_per_room": 2, **changes})


@pytest.fixture()
def offices(tmp_path) -> Path:
    """The two offices with three drawn pieces of furniture (a table and a cabinet in room 1, a desk
    in room 2) and the door line drawn in, as furnished.png often has it (an object outside every room)."""
    rooms, occ = two_offices()
    furnished = np.where(rooms < occ, rooms, occ)
    furnished[px(3.5) : px(4.5), px(1.0) : px(3.0)] = 211
    furnished[px(0.5) : px(1.0), px(4.0) : px(5.0)] = 211
    furnished[px(1.0) : px(1.6), px(8.0) : px(9.5)] = 211
    return write_building(tmp_path / "offices", rooms, occ, furnished)


def _split(d, split: str):
    """The points and true poses of a split's sets (a dataset holds the training sets first)."""
    idx = d.indices(split)
    lo, hi = (d.offsets[idx[0]], d.offsets[idx[-1] + 1])
    return d.points[lo:hi], d.images[idx]


def test_a_spec_without_the_new_keys_keeps_its_canonical_json():
    # the text main (8678082) wrote for this table: data and cache keys of existing configs stay
    table = {"buildings": "/x", "doors": "open", "test_furniture": "drawn", "select": ["a"], "test_per_room": 3}
    pinned = ('{"doors":"open","min_room_area_m2":2.0,"problem_space_m":[16.0,12.7],"select":["a"],"simulation":'
              '{"exploration":{"fire_every_m":0.5,"min_leg_m":1.0,"robot_radius_m":0.25,"waypoints":8},"seed":0,"sonar":'
              '{"beam_deg":30.0,"incidence_cutoff_deg":40.0,"max_range":10.7,"min_range":0.15,"sub_rays":7,"transducers":24},'
              '"start_heading_error_deg":0.0,"test_corruption":{"rotation_deg":18.0,"sonar":0.15,"translation":0.1},'
              '"test_per_room":3,"train_corruption":{"rotation_deg":9.0,"sonar":0.05,"translation":0.05},"train_per_room":16},'
              '"source":"buildings","test_furniture":"drawn"}')
    assert BuildingsSpec.from_mapping(table).canonical_json() == pinned
    # the new keys at their defaults add nothing
    same = {**table, "test_doors": "open", "test_furniture_shift_m": 0, "test_furniture_remove": 0.0}
    assert BuildingsSpec.from_mapping(same).canonical_json() == pinned
    assert BuildingsSpec.from_mapping({**table, "test_doors": "closed"}).to_dict()["test_doors"] == "closed"


@pytest.mark.skipif(not WILLOW.is_dir(), reason="needs ../shared/slam-maps/willow beside the repository")
def test_the_committed_willow_report_keeps_its_cell_and_dataset_keys():
    cells = expand(load_config(ROOT / "benchmark" / "configs" / "studies" / "own_building" / "willow.toml"))
    with open(ROOT / "reports" / "studies" / "own_building" / "willow" / "results.csv") as f:
        rows = {(r["cell_key"], r["dataset_key"]) for r in csv.DictReader(f)}
    assert {(c.key, c.source.data_key()) for c in cells} <= rows


def test_test_doors_changes_only_the_test_sets(offices):
    closed, opened = generate_buildings(_spec(offices)), generate_buildings(_spec(offices, doors="open"))
    for doors, test_doors, train_like, test_like in (("closed", "open", closed, opened), ("open", "closed", opened, closed)):
        d = generate_buildings(_spec(offices, doors=doors, test_doors=test_doors))
        for got, want in ((_split(d, "train"), _split(train_like, "train")), (_split(d, "test"), _split(test_like, "test"))):
            assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_test_doors_lists_are_one_dataset_per_pair(offices):
    table = {"buildings": str(offices), "doors": ["closed", "open"], "test_doors": ["closed", "open"]}
    parts = BuildingsSource.from_table(table, offices, "[dataset]").parts()
    assert [(p.spec.doors, p.spec.doors_of("test")) for p in parts] == [
        ("closed", "closed"), ("closed", "open"), ("open", "closed"), ("open", "open")]
    assert [p.spec.test_doors for p in parts] == [None, "open", "closed", None]
    assert [p.row_values()["test_doors"] for p in parts] == ["closed", "open", "closed", "open"]


def test_no_change_is_the_drawn_furniture_and_removing_all_is_none(offices):
    drawn = generate_buildings(_spec(offices, test_furniture="drawn"))
    still = generate_buildings(_spec(offices, test_furniture="drawn", test_furniture_shift_m=0, test_furniture_remove=0))
    assert np.array_equal(drawn.points, still.points) and np.array_equal(drawn.images, still.images)
    for doors in ("closed", "open"):  # open: the door line drawn in furnished.png is removed too
        gone = generate_buildings(_spec(offices, doors=doors, test_furniture="drawn", test_furniture_remove=1.0))
        plain = generate_buildings(_spec(offices, doors=doors))
        assert np.array_equal(gone.points, plain.points) and np.array_equal(gone.images, plain.images)
    moved = generate_buildings(_spec(offices, test_furniture="drawn", test_furniture_shift_m=0.5))
    assert np.array_equal(_split(moved, "train")[0], _split(generate_buildings(_spec(offices)), "train")[0])  # training never sees furniture
    assert not np.array_equal(_split(moved, "test")[0], _split(drawn, "test")[0])


def test_shifted_objects_move_and_stay_on_their_rooms_floor(offices):
    b = load_building(offices)
    objects = drawn_objects(b)
    assert [(o.room, len(o.rows)) for o in objects] == [(1, 200), (2, 360), (0, 40), (1, 800)]
    moved = furnished_building(b, "drawn", 0, 0.25, shift_m=0.5)
    assert not np.array_equal(moved.furnished, b.furnished)
    again = furnished_building(b, "drawn", 0, 0.25, shift_m=0.5)
    assert np.array_equal(moved.furnished, again.furnished)  # seeded
    furniture = ~moved.furnished
    assert furniture.sum() == sum(len(o.rows) for o in objects)  # every object kept whole
    door = objects[2]
    assert np.all(furniture[door.rows, door.cols])  # outside every room: never moved
    furniture[door.rows, door.cols] = False
    assert np.all(b.labels[furniture] > 0)  # the others on a room's floor, never on a wall or door line
    for o in drawn_objects(moved):
        assert np.all(b.labels[o.rows, o.cols] == o.room)
    half = ~furnished_building(b, "drawn", 0, 0.25, remove_p=0.5).furnished
    sizes = [len(o.rows) for o in objects]
    assert half.sum() in {sum(s for s, k in zip(sizes, keep) if k) for keep in itertools.product((0, 1), repeat=4)}
    assert np.all(~b.furnished[half])  # removed, not moved


def test_generated_furniture_is_seeded_against_walls_clear_of_doors_and_keeps_free_space_connected(offices):
    b = load_building(offices)
    first, again, other = (generated_objects(b, s, 0.25) for s in (0, 0, 1))
    assert len(first) == 6  # 30 m^2 per office: 3 each
    assert all(np.array_equal(o.rows, p.rows) and np.array_equal(o.cols, p.cols) for o, p in zip(first, again))
    assert any(not np.array_equal(o.rows, p.rows) or not np.array_equal(o.cols, p.cols) for o, p in zip(first, other))
    free = b.map.free()
    door = (b.labels == 0) & free
    wall = ~free
    near_door = distance_transform_edt(~door) * b.map.resolution < DOOR_CLEARANCE_M
    covered = np.zeros(b.map.shape, bool)
    for o in first:
        assert np.all(b.labels[o.rows, o.cols] == o.room) and not near_door[o.rows, o.cols].any()
        assert not covered[o.rows, o.cols].any()
        covered[o.rows, o.cols] = True
        # one side against a wall: a whole row or column of the object touches wall pixels
        sides = [wall[o.rows.min() - 1, o.cols].mean(), wall[o.rows.max() + 1, o.cols].mean(),
                 wall[o.rows, o.cols.min() - 1].mean(), wall[o.rows, o.cols.max() + 1].mean()]
        assert max(sides) >= 0.8
    clearance_px = (0.25 + CELL_M * np.sqrt(0.5)) / b.map.resolution + np.sqrt(2.0)
    for room in b.rooms:
        floor = b.labels == room.label
        assert _parts(floor & ~covered, clearance_px) == _parts(floor, clearance_px) == 1
    # the datasets: training untouched, test sets around the generated furniture, moved and removed too
    plain = generate_buildings(_spec(offices))
    gen = generate_buildings(_spec(offices, test_furniture="generated"))
    assert np.array_equal(_split(gen, "train")[0], _split(plain, "train")[0])
    assert not np.array_equal(_split(gen, "test")[0], _split(plain, "test")[0])
    changed = generate_buildings(_spec(offices, test_furniture="generated", test_furniture_shift_m=0.5, test_furniture_remove=0.5))
    assert not np.array_equal(_split(changed, "test")[0], _split(gen, "test")[0])
    (offices / "furnished.png").unlink()  # generated furniture needs no furnished.png
    assert np.array_equal(generate_buildings(_spec(offices, test_furniture="generated")).points, gen.points)


def test_bad_values_are_refused_in_one_line(offices, tmp_path, capsys):
    with pytest.raises(InputError, match=r"test_doors = 'ajar': must be one of 'closed', 'open'"):
        _spec(offices, test_doors="ajar")
    for key in ("test_furniture_shift_m", "test_furniture_remove"):
        with pytest.raises(InputError, match=rf"\[dataset\]\.{key} = 0.5: moves or removes test furniture, but "
                                             r'test_furniture = "none"; set test_furniture = "drawn"'):
            _spec(offices, **{key: 0.5})
    with pytest.raises(InputError, match=r"test_furniture_remove = 2: must be"):
        _spec(offices, test_furniture="drawn", test_furniture_remove=2)
    config = tmp_path / "bad.toml"
    head = f'[dataset]\nsource = "buildings"\nbuildings = "{offices}"\ntrain_per_room = 1\ntest_per_room = 1\n'
    for body in ('test_furniture = ["drawn", "none"]\ntest_furniture_shift_m = 0.5\n',
                 'test_furniture = "none"\n[robustness]\nfurniture_shift_m = [0.5]\n',
                 'test_doors = ["open", "ajar"]\n'):
        config.write_text(head + body.replace("[robustness]", '[[method]]\nname = "driftmatch"\n[robustness]')
                          + ('' if "[robustness]" in body else '[[method]]\nname = "driftmatch"\n'))
        assert main(["run", str(config), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and ("moves or removes test furniture" in err[0] or "test_doors" in err[0]), err


def test_show_draws_the_test_furniture(offices, tmp_path, capsys):
    for target, furniture in ((str(offices), "generated"), (f"{offices}:1", "drawn"), (f"{offices}:2", "generated")):
        out = tmp_path / f"{furniture}-{target[-1]}.png"
        assert main(["show", target, "--furniture", furniture, "--out", str(out)]) == 0 and out.stat().st_size > 0
    (offices / "furnished.png").unlink()
    assert main(["show", str(offices), "--furniture", "drawn", "--out", str(tmp_path / "x.png")]) == 2
    assert "furnished.png: missing; test furniture \"drawn\" (--furniture drawn, or the config's test_furniture) needs it" in capsys.readouterr().err


def test_furniture_axes_re_test_the_datasets_own_furniture(offices):
    def source(**keys):
        return BuildingsSource.from_table({"buildings": str(offices), **keys}, offices, "[dataset]")

    generated = source(test_furniture="generated", test_furniture_remove=0.25)
    assert generated.at_condition({"furniture_drawn": 1}) is generated  # furnished: its own furniture
    bare = generated.at_condition({"furniture_drawn": 0}).spec
    assert bare.test_furniture == "none" and bare.simulation.test_furniture_remove == 0 and bare.simulation.train_per_room == 0
    moved = generated.at_condition({"furniture_shift_m": 0.5}).spec
    assert (moved.test_furniture, moved.simulation.test_furniture_shift_m, moved.simulation.test_furniture_remove) == ("generated", 0.5, 0.25)
    assert generated.row_values()["furniture_drawn"] == 1.0 and source().row_values()["furniture_drawn"] == 0.0
    assert source().at_condition({"furniture_drawn": 1}).spec.test_furniture == "drawn"
    with pytest.raises(InputError, match=r'^\[robustness\] furniture_remove: moves or removes test furniture, but \[dataset\] '
                                         r'test_furniture = "none"; set test_furniture = "drawn"'):
        source().at_condition({"furniture_remove": 0.5})


def test_a_list_of_test_furniture_gives_one_dataset_each(offices):
    from gslbench.datasets.buildings.source import BuildingsSource

    source = BuildingsSource.from_table({"buildings": str(offices), "train_per_room": 1, "test_per_room": 1,
                                         "test_furniture": ["none", "drawn"]}, offices.parent, "[dataset]")
    assert [part.spec.test_furniture for part in source.parts()] == ["none", "drawn"]
