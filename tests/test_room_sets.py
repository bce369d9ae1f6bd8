"""Mixed room sets (``rooms = ["builtin", "path", ...]``) and ``gslbench rooms [SOURCE...]``."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from gslbench.benchmark.cli.main import main
from gslbench.benchmark.cli.rooms_command import lookalikes
from gslbench.benchmark.harness.config import load_config
from gslbench.datasets.errors import InputError
from gslbench.datasets.rooms import load_rooms, rooms_digest
from gslbench.datasets.simulator.spec import DatasetSpec

BUILTIN = ["office-a", "office-b", "lab-a", "lab-b", "lecture-room", "l-shaped", "corridor-junction",
           "conference", "workshop", "storage"]


def room_folder(path: Path, *names: str, width: float = 5.0) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    for i, name in enumerate(names):
        room = {"name": name, "boundary": [[0, 0], [width, 0], [width, 4], [0, 4]],
                "obstacles": [[[1 + 0.5 * i, 1], [2 + 0.5 * i, 1], [2 + 0.5 * i, 2], [1 + 0.5 * i, 2]]]}
        (path / f"{i:02d}-{name}.json").write_text(json.dumps(room))
    return path


def test_builtin_as_a_string_or_a_one_element_list_keeps_its_dataset_key():
    plain = DatasetSpec()
    assert DatasetSpec.from_mapping({"rooms": "builtin"}).key() == plain.key()
    assert DatasetSpec.from_mapping({"rooms": ["builtin"]}) == plain
    assert rooms_digest(("builtin",)) == rooms_digest("builtin")


def test_a_mixed_set_has_each_sets_rooms_in_turn(tmp_path):
    own = room_folder(tmp_path / "own", "cellar", "attic")
    spec = DatasetSpec.from_mapping({"rooms": ["builtin", str(own)]})
    assert spec.rooms == ("builtin", str(own))
    assert [r.name for r in load_rooms(spec.rooms)] == BUILTIN + ["cellar", "attic"]
    assert spec.key() != DatasetSpec().key()
    reversed_spec = DatasetSpec.from_mapping({"rooms": [str(own), "builtin"]})
    assert [r.name for r in load_rooms(reversed_spec.rooms)][:2] == ["cellar", "attic"]
    assert reversed_spec.key() != spec.key()  # the class order differs


def test_config_folders_in_a_list_are_relative_to_the_config(tmp_path):
    room_folder(tmp_path / "rooms", "cellar")
    config = tmp_path / "c.toml"
    config.write_text(textwrap.dedent("""
        [dataset]
        rooms = ["builtin", "rooms"]
        [[method]]
        name = "nearest-centroid"
    """))
    assert load_config(config).source.spec.rooms == ("builtin", str((tmp_path / "rooms").resolve()))


@pytest.mark.parametrize("value, message", [
    (["builtin", "builtin"], "names a room set twice"),
    ([], "must be \"builtin\", a folder of room files, or a list of these"),
    (["builtin", 3], "must be \"builtin\", a folder of room files, or a list of these"),
])
def test_bad_room_lists_are_refused_in_one_line(value, message):
    with pytest.raises(InputError, match=message):
        DatasetSpec.from_mapping({"rooms": value})


def test_a_name_used_in_two_sets_is_refused(tmp_path):
    own = room_folder(tmp_path / "own", "office-a")
    with pytest.raises(InputError, match="name: 'office-a' is already used by builtin:01-office-a.json"):
        load_rooms(("builtin", str(own)))


def test_the_builtin_lookalikes_are_the_two_pairs():
    alike = lookalikes(load_rooms("builtin"))
    assert {name: others for name, others in alike.items() if others} == {
        "office-a": ["office-b"], "office-b": ["office-a"], "lab-a": ["lab-b"], "lab-b": ["lab-a"]}


def test_gslbench_rooms_lists_size_obstacles_and_lookalikes(tmp_path, capsys):
    own = room_folder(tmp_path / "own", "cellar", "attic")
    room_folder(tmp_path / "wide", "hall", width=7.0)
    assert main(["rooms", "builtin", str(own), str(tmp_path / "wide")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    rows = {c[2].strip(): [x.strip() for x in c] for c in (line.split("|") for line in lines[2:])}
    assert list(rows) == BUILTIN + ["cellar", "attic", "hall"]
    assert rows["cellar"][3] == "5.00 x 4.00" and rows["cellar"][4] == "20.0" and rows["cellar"][6].startswith("1 (")
    assert rows["cellar"][7] == "attic" and rows["hall"][7] == "–"  # same walls, other furniture; other walls
    assert rows["office-a"][7] == "office-b"
    assert main(["rooms"]) == 0 and len(capsys.readouterr().out.strip().splitlines()) == 2 + 10


def test_gslbench_rooms_refuses_a_missing_folder_in_one_line(tmp_path, capsys):
    assert main(["rooms", str(tmp_path / "nowhere")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
