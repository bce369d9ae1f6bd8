"""``gslbench show BUILDING[:ROOM]``: a building with its rooms numbered, or one room's runs.

The room figure is the polygon rooms' figure (paper figures 1-4) on a building map: the walls
the sonar sees, true and dead-reckoned trajectories, mapped points and the 29 x 29 character,
without corruption and at the test corruption, from the same random streams. Both draw the test
sets' furniture when the spec has some (``test_furniture``, ``--furniture``:
:func:`gslbench.datasets.buildings.furnish.furnished_building`). With ``--graph`` the building's
room graph (:func:`gslbench.datasets.buildings.graph.room_graph`) is drawn on its map as well,
as ``graph.png`` beside the building figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gslbench.datasets.buildings.building import Building, BuildingRoom
from gslbench.datasets.buildings.furnish import furnished_building, map_floor
from gslbench.datasets.buildings.generate import classes
from gslbench.datasets.buildings.graph import RoomGraph, room_graph
from gslbench.datasets.buildings.maps import map_yamls
from gslbench.datasets.buildings.simulate import BuildingRoomModel
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.datasets.errors import InputError
from gslbench.datasets.safe_io import atomic_write
from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.generate import SPLIT_IDS, simulate_run
from gslbench.datasets.simulator.spec import Corruption

from gslbench.benchmark.report.building_map import draw_building_map, room_centre

#: file name of the room graph figure (``--graph``), written beside the building figure
GRAPH_IMAGE = "graph.png"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_building_figure(building: Building, out: Path | None, furniture: str = "none") -> Path:
    """The whole building with its rooms numbered (and its test furniture, in black, unless
    ``furniture`` is ``"none"``); returns the PNG written (``BUILDING.png`` by default)."""
    plt = _pyplot()
    h, w = building.map.shape
    fig, ax = plt.subplots(figsize=(min(16, 3 + w / 90), min(14, 2 + h / 90)))
    draw_building_map(ax, building)
    if furniture != "none":
        occ = building.map
        x0, y0 = occ.origin
        overlay = np.zeros((h, w, 4))
        overlay[map_floor(building) & ~building.furnished] = [0.0, 0.0, 0.0, 0.85]
        ax.imshow(overlay, extent=(x0, x0 + w * occ.resolution, y0, y0 + h * occ.resolution), interpolation="nearest")
    ax.set_title(f"{building.name}: {len(building.rooms)} rooms"
                 + (f", {len(building.left_out)} left out (red)" if building.left_out else "")
                 + (f", test furniture {furniture} (black)" if furniture != "none" else ""))
    if building.left_out:
        notes = "\n".join(f"room {r.number}: {r.reason}" for r in building.left_out)
        ax.text(0.01, 0.01, notes, transform=ax.transAxes, fontsize=6, color="darkred", va="bottom", ha="left",
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
    fig.tight_layout()
    path = Path(out) if out is not None else Path(f"{building.name}.png")
    atomic_write(path, lambda f: fig.savefig(f, dpi=110, format="png"), root=path.parent if out is not None else Path.cwd())
    plt.close(fig)
    return path


def draw_building_room_figure(spec: BuildingsSpec, building: Building, room: BuildingRoom, out: Path | None) -> Path:
    """One room's test-style run without and with the spec's test corruption (module docstring)."""
    from gslbench.benchmark.cli.show_figure import draw_run_panels

    plt = _pyplot()
    sim = spec.simulation
    index = next(i for i, (_, r) in enumerate(classes([building])) if r is room)
    doors = spec.doors_of("test")
    model = BuildingRoomModel(building, room, sim.exploration.robot_radius_m, doors, spec.test_furniture != "none",
                              sim.sonar.max_range)
    keys = stream_keys(sim.seed, SPLIT_IDS["test"], index, 0)
    segs = model.geometry.segs
    x0, y0 = building.map.to_world(np.array([room.rows.stop]), np.array([room.cols.start - 1]))[0]
    x1, y1 = building.map.to_world(np.array([room.rows.start - 1]), np.array([room.cols.stop]))[0]
    pad = 1.0 if doors == "closed" else 3.0
    fig, axes = plt.subplots(2, 2, figsize=(11, 9.5), gridspec_kw={"width_ratios": [1.25, 1]})
    for row, (label, corruption) in enumerate([("no corruption", Corruption()), ("test corruption", sim.test_corruption)]):
        run = simulate_run(model, keys, corruption, sim)
        axes[row, 0].plot(segs[:, [0, 2]].T, segs[:, [1, 3]].T, color="black", lw=1.0, zorder=1)
        draw_run_panels(axes[row], run, label, corruption, (x0 - pad, x1 + pad), (y0 - pad, y1 + pad), legend=row == 0)
    fig.suptitle(f"{room.name} ({room.size_m[0]:.1f} m x {room.size_m[1]:.1f} m, doors {doors}, "
                 f"test furniture {spec.test_furniture}, seed {sim.seed})")
    fig.tight_layout()
    path = Path(out) if out is not None else Path(f"{room.name.replace('/', '-')}.png")
    atomic_write(path, lambda f: fig.savefig(f, dpi=110, format="png"), root=path.parent if out is not None else Path.cwd())
    plt.close(fig)
    return path


def graph_path(out: Path | None) -> Path:
    """Where ``--graph`` writes its figure: :data:`GRAPH_IMAGE` in the building figure's folder.

    Parameters
    ----------
    out : Path or None
        The building figure (``--out``); None for the default, ``BUILDING.png`` in the current folder.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        ``out`` is itself named :data:`GRAPH_IMAGE` (one figure would replace the other).
    """
    if out is None:
        return Path(GRAPH_IMAGE)
    if Path(out).name == GRAPH_IMAGE:
        raise InputError(f"--out {out}: --graph writes {GRAPH_IMAGE} beside the building figure; "
                         "give the building figure another name")
    return Path(out).parent / GRAPH_IMAGE


def _draw_graph(ax, building: Building, graph: RoomGraph) -> None:
    """The graph's nodes at their rooms' centres, its doors, and one edge per door through its centre."""
    centre = {r.number: room_centre(building, r) for r in (*building.rooms, *building.left_out)}
    for door in graph.doors:
        (xa, ya), (xb, yb) = centre[door.rooms[0]], centre[door.rooms[1]]
        ax.plot([xa, door.centre[0], xb], [ya, door.centre[1], yb], color="dimgrey", lw=1.2, zorder=3)
    styles = ((graph.rooms, "o", "tab:blue", "class room"), (graph.transit, "s", "tab:orange", "transit room"))
    for numbers, marker, colour, kind in styles:
        if not numbers:
            continue
        xy = np.array([centre[n] for n in numbers])
        ax.scatter(xy[:, 0], xy[:, 1], s=160, marker=marker, color=colour, edgecolor="black", zorder=4,
                   label=f"{kind} ({len(numbers)})")
        for n, (x, y) in zip(numbers, xy):
            ax.text(x, y, str(n), ha="center", va="center", fontsize=6, color="white", weight="bold", zorder=5)
    if graph.doors:
        doors = np.array([d.centre for d in graph.doors])
        ax.scatter(doors[:, 0], doors[:, 1], s=30, marker="D", color="crimson", edgecolor="black", zorder=5,
                   label=f"door ({len(graph.doors)})")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)


def draw_graph_figure(building: Building, graph: RoomGraph, path: Path, root: Path) -> Path:
    """The building's map (rooms tinted) with its room graph drawn on it; returns ``path``.

    Parameters
    ----------
    building : Building
        The building drawn.
    graph : RoomGraph
        Its room graph (:func:`~gslbench.datasets.buildings.graph.room_graph`).
    path : Path
        The PNG to write (:func:`graph_path`).
    root : Path
        The folder the file must stay in (the safe write layer's ``root``).

    Returns
    -------
    Path
    """
    plt = _pyplot()
    h, w = building.map.shape
    fig, ax = plt.subplots(figsize=(min(16, 3 + w / 90), min(14, 2 + h / 90)))
    draw_building_map(ax, building, numbers=False)
    _draw_graph(ax, building, graph)
    ax.set_title(f"{building.name}: room graph, {_count(len(graph.rooms), 'class room')}, "
                 f"{_count(len(graph.transit), 'transit room')}, {_count(len(graph.doors), 'door')}")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, dpi=110, format="png"), root=root)
    plt.close(fig)
    return path


def _count(n: int, noun: str) -> str:
    """``n noun`` with the noun's plural unless ``n`` is 1."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def graph_line(path: Path, graph: RoomGraph) -> str:
    """The line ``--graph`` prints: where its figure is and what it drew."""
    return (f"wrote {path}: room graph of {graph.building}, {_count(len(graph.rooms), 'class room')}, "
            f"{_count(len(graph.transit), 'transit room')}, {_count(len(graph.doors), 'door')}")


def parse_target(target: str, buildings: str | None) -> tuple[Path, int | None] | None:
    """``BUILDING[:ROOM]`` as (building folder, room number), or ``None`` when it names no building.

    BUILDING is a building folder (one holding a map yaml) or a folder name inside ``buildings``.

    Raises
    ------
    InputError
        ROOM is not a number, or BUILDING is not in ``buildings``.
    """
    name, _, room = target.partition(":")
    folder = Path(name)
    if not map_yamls(folder):
        if buildings is None:
            return None
        folder = Path(buildings) / name
        if not map_yamls(folder):
            from gslbench.datasets.buildings.building import building_folders

            names = ", ".join(p.name for p in building_folders(buildings))
            raise InputError(f"show {target!r}: no building {name!r} in {buildings}; choose one of: {names}")
    if room and not room.isdigit():
        raise InputError(f"show {target!r}: ROOM must be a room number (e.g. {name}:3); `gslbench show {name}` numbers them")
    return folder, (int(room) if room else None)


def show_building_command(folder: Path, number: int | None, spec_table: dict, out: Path | None,
                          graph: bool = False) -> list[str]:
    """Draw the building (no room number) or one room's runs; return the lines to print.

    ``spec_table`` holds ``[dataset]`` keys of the buildings source (corruption, doors, seed,
    test furniture, ...); the room's runs are test sets (``test_doors``, the test furniture).
    With ``graph`` (whole buildings only) the room graph is drawn too, as :func:`graph_path`.

    Raises
    ------
    InputError
        ``graph`` with a room number, or with an ``out`` named :data:`GRAPH_IMAGE`; and those of
        the building's loading and furniture.
    """
    if graph and number is not None:
        raise InputError(f"--graph draws a whole building's room graph; drop :{number} (`gslbench show {folder} --graph`)")
    graph_png = graph_path(out) if graph else None
    spec = BuildingsSpec.from_mapping({**spec_table, "buildings": str(folder)})
    building = spec.load()[0]
    if spec.test_furniture != "none":
        sim = spec.simulation
        building = furnished_building(building, spec.test_furniture, sim.seed, sim.exploration.robot_radius_m,
                                      sim.test_furniture_shift_m, sim.test_furniture_remove)
        if building.furnished is None:
            raise InputError(f"{folder / 'furnished.png'}: missing; test furniture \"drawn\" (--furniture drawn, or the "
                             "config's test_furniture) needs it; use \"generated\" instead")
    if number is None:
        lines = [f"wrote {draw_building_figure(building, out, spec.test_furniture)}"]
        if graph_png is not None:
            rooms = room_graph(building)
            root = graph_png.parent if out is not None else Path.cwd()
            lines.append(graph_line(draw_graph_figure(building, rooms, graph_png, root), rooms))
        return lines
    room = building.room(number)
    if room in building.left_out:
        raise InputError(f"{room.name}: left out ({room.reason}); choose a kept room, or change the threshold named")
    return [f"wrote {draw_building_room_figure(spec, building, room, out)}"]
