"""``gslbench rooms [SOURCE...]``: the rooms of a room set, with size, obstacles and lookalikes.

SOURCE is ``builtin`` (the default), a folder of room files, or several of these (mixed, as
``rooms = [...]`` in a config mixes them). A room's *lookalikes* are the other rooms with the
same walls up to a translation (outline vertices equal to 1 cm): only their furniture tells
them apart, the hardest case for a method (the built-in offices and labs come in such pairs).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from tabulate import tabulate

from gslbench.datasets.rooms import Room, load_rooms
from gslbench.datasets.simulator.geometry import signed_area

#: outline vertices are compared at this resolution (metres)
OUTLINE_RESOLUTION_M = 0.01


def outline_key(room: Room) -> tuple:
    """The wall polygon moved to its lower-left corner and rounded to :data:`OUTLINE_RESOLUTION_M`,
    starting at its lowest-then-leftmost vertex (counter-clockwise): equal keys, same walls."""
    b = np.asarray(room.boundary, dtype=np.float64)
    b = np.round((b - b.min(axis=0)) / OUTLINE_RESOLUTION_M).astype(np.int64)
    start = min(range(len(b)), key=lambda i: (b[i, 1], b[i, 0]))
    return tuple(map(tuple, np.roll(b, -start, axis=0)))


def lookalikes(rooms: Sequence[Room]) -> dict[str, list[str]]:
    """Room name -> the other rooms with the same outline (class order)."""
    keys = {r.name: outline_key(r) for r in rooms}
    return {r.name: [o.name for o in rooms if o.name != r.name and keys[o.name] == keys[r.name]] for r in rooms}


def rooms_table(rooms: Sequence[Room]) -> str:
    """One markdown row per room: class index, name, size, floor area, walls, obstacles, lookalikes, file."""
    alike = lookalikes(rooms)
    rows = []
    for i, room in enumerate(rooms):
        w, h = np.ptp(room.boundary, axis=0)
        furniture = sum(abs(signed_area(o)) for o in room.obstacles)
        rows.append([str(i), room.name, f"{w:.2f} x {h:.2f}", f"{abs(signed_area(room.boundary)):.1f}",
                     str(len(room.boundary)), f"{len(room.obstacles)} ({furniture:.1f} m²)",
                     ", ".join(alike[room.name]) or "–", room.source])
    headers = ["class", "room", "size (m)", "floor (m²)", "wall corners", "obstacles", "lookalikes (same walls)", "file"]
    return tabulate(rows, headers=headers, tablefmt="github", disable_numparse=True)


def rooms_command(sources: Sequence[str]) -> int:
    """Print the rooms of ``sources`` (default: the built-in set); return 0.

    Raises
    ------
    InputError
        A folder is missing or empty, or a room file is invalid (one line naming it).
    """
    names = list(sources) or ["builtin"]
    rooms = load_rooms(names[0] if len(names) == 1 else tuple(names))
    print(rooms_table(rooms))
    return 0
