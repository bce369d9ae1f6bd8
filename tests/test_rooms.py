"""Room files: the built-in set and one clear error per kind of bad file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gslbench.datasets.errors import InputError
from gslbench.datasets.rooms import find_room, load_room_file, load_rooms, parse_room

GOOD = {"name": "lab-3", "boundary": [[0, 0], [9.5, 0], [9.5, 7.2], [0, 7.2]],
        "obstacles": [[[1.0, 1.0], [2.2, 1.0], [2.2, 1.8], [1.0, 1.8]]]}


def _write(folder: Path, name: str, data) -> Path:
    path = folder / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def test_builtin_rooms():
    rooms = load_rooms("builtin")
    assert len(rooms) == 10
    assert len({r.name for r in rooms}) == 10
    sizes = [tuple(np.ptp(r.boundary, axis=0)) for r in rooms]
    assert all(w <= 16 and h <= 12.7 for w, h in sizes)
    assert len(set(sizes)) >= 6  # different sizes
    assert any(len(r.boundary) > 4 for r in rooms)  # not only rectangles
    # at least two pairs share an outline and differ only in furniture
    pairs = [(a.name, b.name) for i, a in enumerate(rooms) for b in rooms[i + 1:]
             if a.boundary.shape == b.boundary.shape and np.allclose(a.boundary, b.boundary)]
    assert len(pairs) >= 2
    for a, b in pairs:
        ra, rb = find_room(a)[0], find_room(b)[0]
        assert len(ra.obstacles) != len(rb.obstacles) or not all(
            o.shape == p.shape and np.allclose(o, p) for o, p in zip(ra.obstacles, rb.obstacles))


def test_good_file_loads_counter_clockwise(tmp_path):
    data = dict(GOOD, boundary=GOOD["boundary"][::-1])
    room = load_room_file(_write(tmp_path, "lab.json", data))
    assert room.name == "lab-3" and len(room.obstacles) == 1
    assert room.segments().shape == (8, 4) and room.vertices().shape == (8, 2)
    x, y = room.boundary[:, 0], room.boundary[:, 1]
    assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0


def test_obstacles_optional():
    room = parse_room(json.dumps({"name": "empty", "boundary": GOOD["boundary"]}), "e.json")
    assert room.obstacles == ()


@pytest.mark.parametrize("text, field, reason", [
    ('{"name": "x", "boundary": [[0, 0], [1, 0]', "not valid JSON", "line 1"),
    (json.dumps({"boundary": GOOD["boundary"]}), "name", "missing required field"),
    (json.dumps({"name": "x"}), "boundary", "missing required field"),
    (json.dumps(dict(GOOD, obstacle=[])), "obstacle", "unknown field"),
    (json.dumps(dict(GOOD, boundary=[[0, 0], [4, 4], [4, 0], [0, 4]])), "boundary", "self-intersecting at (2, 2)"),
    (json.dumps(dict(GOOD, obstacles=[[[10, 1], [11, 1], [11, 2], [10, 2]]])), "obstacles[0]", "lies outside the boundary"),
    (json.dumps(dict(GOOD, obstacles=[[[9.5, 1], [11, 1], [11, 2], [9.5, 2]]])), "obstacles[0]", "no area inside the room"),
    (json.dumps(dict(GOOD, obstacles=[[[-1, -1], [11, -1], [11, 8], [-1, 8]]])), "obstacles", "cover the whole room"),
    (json.dumps(dict(GOOD, obstacles=[[[1, 1], [3, 3], [3, 1], [1, 3]]])), "obstacles[0]", "self-intersecting"),
    (json.dumps(dict(GOOD, boundary=[[0, 0], [17, 0], [17, 5], [0, 5]])), "boundary", "larger than the 16 m x 12.7 m"),
    (json.dumps(dict(GOOD, boundary=[[0, 0], [5, 0], [5, 13], [0, 13]], obstacles=[])), "boundary", "5 m x 13 m"),
    (json.dumps(dict(GOOD, boundary=[[0, 0], [1, 0], [2, 0]])), "boundary", "zero area"),
    (json.dumps(dict(GOOD, boundary=[[0, 0], ["a", 0], [2, 2]])), "boundary[1]", "finite numbers"),
    (json.dumps(dict(GOOD, boundary=[[0, 0], [3, 0]])), "boundary", "at least 3"),
    (json.dumps(dict(GOOD, boundary=[[0, 0], [3, 0], [3, 0], [0, 3]])), "boundary[1]", "repeated vertex"),
    ('[1, 2]', "top level", "JSON object"),
])
def test_each_bad_file_gets_its_own_clear_error(tmp_path, text, field, reason):
    path = _write(tmp_path, "bad.json", text)
    with pytest.raises(InputError) as err:
        load_room_file(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: ")
    assert field in msg and reason in msg


def test_folder_is_a_room_set_in_file_name_order(tmp_path):
    _write(tmp_path, "b.json", dict(GOOD, name="second"))
    _write(tmp_path, "a.json", dict(GOOD, name="first"))
    (tmp_path / "notes.txt").write_text("ignored")
    assert [r.name for r in load_rooms(tmp_path)] == ["first", "second"]
    room, room_set = find_room("second", str(tmp_path))
    assert room.name == "second" and len(room_set) == 2


def test_duplicate_names_refused(tmp_path):
    _write(tmp_path, "a.json", GOOD)
    _write(tmp_path, "b.json", GOOD)
    with pytest.raises(InputError, match=r"b\.json: name: 'lab-3' is already used by .*a\.json"):
        load_rooms(tmp_path)


def test_missing_or_empty_folder(tmp_path):
    with pytest.raises(InputError, match="not a folder"):
        load_rooms(tmp_path / "nope")
    with pytest.raises(InputError, match="no \\*.json room files"):
        load_rooms(tmp_path)


def test_find_room_unknown_name_lists_choices():
    with pytest.raises(InputError, match="office-a"):
        find_room("kitchen")


def test_find_room_by_path(tmp_path):
    path = _write(tmp_path, "mine.json", GOOD)
    room, room_set = find_room(str(path))
    assert room.name == "lab-3" and room_set == [room]


def test_editing_a_room_file_changes_the_dataset_key(tmp_path):
    from gslbench.datasets.simulator.spec import DatasetSpec

    room = {"name": "box", "boundary": [[0, 0], [5, 0], [5, 4], [0, 4]], "obstacles": []}
    (tmp_path / "box.json").write_text(json.dumps(room))
    spec = DatasetSpec(rooms=str(tmp_path))
    before = spec.key()
    assert spec.key() == before  # stable
    room["obstacles"] = [[[1, 1], [2, 1], [2, 2], [1, 2]]]
    (tmp_path / "box.json").write_text(json.dumps(room))
    assert spec.key() != before


def _free_area(room) -> float:
    """Even-odd area of the walls: outer rings and holes are oriented oppositely."""
    from gslbench.datasets.simulator.geometry import signed_area

    return abs(sum(signed_area(r) for r in room.walls))


@pytest.mark.parametrize("obstacles, free_area, n_walls", [
    # an L-shaped desk of two touching rectangles: one outline
    ([[[1, 1], [3, 1], [3, 2], [1, 2]], [[1, 2], [2, 2], [2, 4], [1, 4]]], 9.5 * 7.2 - 2 - 2, 2),
    # a cupboard against the west wall: the wall gets a notch, no separate obstacle
    ([[[0, 1], [1, 1], [1, 2], [0, 2]]], 9.5 * 7.2 - 1, 1),
    # a cupboard drawn across the wall line: clipped to the room
    ([[[-0.5, 1], [1, 1], [1, 2], [-0.5, 2]]], 9.5 * 7.2 - 1, 1),
    # overlapping boxes and one inside another: their union
    ([[[1, 1], [5, 1], [5, 5], [1, 5]], [[2, 2], [3, 2], [3, 3], [2, 3]], [[4, 4], [6, 4], [6, 6], [4, 6]]], 9.5 * 7.2 - 16 - 3, 2),
])
def test_obstacles_may_touch_and_overlap_like_real_furniture(obstacles, free_area, n_walls):
    room = parse_room(json.dumps(dict(GOOD, obstacles=obstacles)), "real.json")
    assert len(room.obstacles) == len(obstacles)  # as written
    assert len(room.walls) == n_walls  # what the sonar and the planner see
    assert _free_area(room) == pytest.approx(free_area)


def test_touching_furniture_is_simulated_as_its_union():
    from gslbench.datasets.simulator.generate import RoomModel, simulate_run
    from gslbench.datasets.simulator.corruption import stream_keys
    from gslbench.datasets.simulator.geometry import points_in_polygon
    from gslbench.datasets.simulator.spec import DatasetSpec

    desk = [[[1, 1], [3, 1], [3, 2], [1, 2]], [[1, 2], [2, 2], [2, 4], [1, 4]]]
    room = parse_room(json.dumps(dict(GOOD, obstacles=desk)), "desk.json")
    spec = DatasetSpec()
    run = simulate_run(RoomModel(room, 0.25), stream_keys(0, 0, 0, 0), spec.train_corruption, spec)
    for o in room.obstacles:  # the robot never enters the desk, nothing echoes from inside it
        assert not points_in_polygon(run.poses_true[:, :2], np.array(o, dtype=float)).any()
        inner = points_in_polygon(run.points_true, np.array(o, dtype=float))
        assert inner.mean() < 0.01


def test_builtin_rooms_keep_their_polygons_as_written():
    for room in load_rooms("builtin"):
        assert room.walls == ()  # strictly inside and apart: the datasets stay bit-identical
