"""``gslbench show BUILDING --graph``: the room graph (issue 23) drawn on the map as graph.png."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from PIL import Image

from building_maps import corridor_building, write_building
from gslbench.benchmark.cli.main import main
from gslbench.datasets.buildings.building import load_building
from gslbench.datasets.buildings.graph import room_graph

COUNTS = re.compile(r"(\d+) class rooms?, (\d+) transit rooms?, (\d+) doors?$")


@pytest.fixture
def corridor(tmp_path: Path) -> Path:
    return write_building(tmp_path / "corridor", *corridor_building())


def _assert_png(path: Path) -> None:
    """``path`` is a readable PNG image of some size."""
    with Image.open(path) as image:
        assert image.format == "PNG" and min(image.size) > 100
        image.verify()


def test_graph_png_beside_the_building_figure_with_room_graphs_counts(corridor, tmp_path, capsys):
    figure = tmp_path / "out" / "corridor.png"
    assert main(["show", str(corridor), "--graph", "--out", str(figure)]) == 0
    lines = capsys.readouterr().out.splitlines()
    graph_png = tmp_path / "out" / "graph.png"
    assert lines[0] == f"wrote {figure}" and len(lines) == 2  # the building figure as before, then one line
    assert lines[1].startswith(f"wrote {graph_png}: room graph of corridor, ")
    _assert_png(figure)
    _assert_png(graph_png)
    graph = room_graph(load_building(corridor))
    counts = tuple(int(n) for n in COUNTS.search(lines[1]).groups())
    assert counts == (len(graph.rooms), len(graph.transit), len(graph.doors)) == (4, 1, 4)


def test_graph_png_goes_to_the_current_folder_by_default(corridor, tmp_path, monkeypatch, capsys):
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    assert main(["show", str(corridor), "--graph"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "wrote corridor.png", "wrote graph.png: room graph of corridor, 4 class rooms, 1 transit room, 4 doors"]
    _assert_png(here / "graph.png")


def test_without_graph_nothing_changes(corridor, tmp_path, capsys):
    figure = tmp_path / "out" / "corridor.png"
    assert main(["show", str(corridor), "--out", str(figure)]) == 0
    assert capsys.readouterr().out.splitlines() == [f"wrote {figure}"]
    assert sorted(p.name for p in figure.parent.iterdir()) == ["corridor.png"]


@pytest.mark.parametrize("target, out, message", [
    ("{corridor}", "graph.png", "--graph writes graph.png beside the building figure; give the building figure another name"),
    ("{corridor}:1", "room.png", "--graph draws a whole building's room graph; drop :1"),
    ("office-a", "room.png", "--graph draws a building's room graph; give BUILDING"),
])
def test_graph_bad_input_is_one_line_and_writes_nothing(corridor, tmp_path, capsys, target, out, message):
    folder = tmp_path / "out"
    assert main(["show", target.format(corridor=corridor), "--graph", "--out", str(folder / out)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gslbench show: error: ") and message in err[0], err
    assert captured.out == "" and not folder.exists()
