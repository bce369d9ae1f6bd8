"""Small synthetic building folders in the ROS map_server layout, written by the tests themselves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

#: metres per pixel of the synthetic maps
RES = 0.05
WALL, OUTSIDE, FLOOR = 0, 205, 255


def px(metres: float) -> int:
    """Metres as whole pixels."""
    return int(round(metres / RES))


def write_building(
    folder: Path,
    rooms: np.ndarray,
    occupancy: np.ndarray | None = None,
    furnished: np.ndarray | None = None,
    yaml_text: str | None = None,
) -> Path:
    """Write map.png, map.yaml, rooms.png (and furnished.png) into ``folder``.

    ``occupancy`` defaults to ``rooms`` (no door lines); ``furnished`` is left out when None.
    """
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(rooms.astype(np.uint8)).save(folder / "rooms.png")
    Image.fromarray((rooms if occupancy is None else occupancy).astype(np.uint8)).save(folder / "map.png")
    if furnished is not None:
        Image.fromarray(furnished.astype(np.uint8)).save(folder / "furnished.png")
    if yaml_text is None:
        yaml_text = f"image: map.png\nresolution: {RES}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    (folder / "map.yaml").write_text(yaml_text)
    return folder


def two_offices(door_value: int = WALL) -> tuple[np.ndarray, np.ndarray]:
    """A 12.2 m x 5.2 m floor: two 6 m x 5 m offices side by side, a doorway between them.

    Returns ``(rooms, occupancy)``: in ``rooms`` the doorway is closed by a line of
    ``door_value``, in ``occupancy`` it is open. Walls are 2 px (0.1 m) thick.
    """
    h, w = px(5.2), px(12.2)
    occ = np.full((h, w), FLOOR, dtype=np.uint8)
    occ[:2, :] = occ[-2:, :] = WALL
    occ[:, :2] = occ[:, -2:] = WALL
    mid = w // 2
    occ[:, mid - 1 : mid + 1] = WALL
    door = slice(px(2.0), px(3.0))
    occ[door, mid - 1 : mid + 1] = FLOOR
    rooms = occ.copy()
    rooms[door, mid - 1 : mid + 1] = door_value
    return rooms, occ


#: the ``[[dataset.part]]`` tables of a pool of the buildings under ``maps/`` and the built-in rooms
POOL_PARTS = """
[[dataset.part]]
source = "buildings"
buildings = "maps"
per_building = false

[[dataset.part]]
source = "rooms"
rooms = "builtin"
label = "builtin"
"""
