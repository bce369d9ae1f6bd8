"""Simulating the robot in one room of a building: the room simulator's physics on a raster map.

The same kernels as the polygon rooms (:mod:`gslbench.datasets.simulator`): exploration with
the south-west leg (§4.1), the sonar ring and its echo model, the 6-sigma corruption and
dead-reckoned mapping (§2.2). Only the geometry comes from pixels (:mod:`.raster`):

* ``doors = "closed"``: the sonar sees the room's own outline in ``rooms.png`` (its door lines
  are walls);
* ``doors = "open"``: the sonar sees every non-free pixel of the occupancy map (ROS
  semantics: occupied or unknown) within ``max_range`` of the room, so it looks through
  doorways into the neighbouring rooms; the robot still explores only its own room;
* ``furnished = True`` (test sets of ``test_furniture = "drawn"``): the furniture of
  ``furnished.png`` (its non-floor pixels, :data:`~.building.NEAR_WHITE`) is added to the walls
  the sonar sees and removed from the floor the robot may use.

Solid specks smaller than :data:`~.building.SPECK_AREA_M2` are ignored throughout.
"""

from __future__ import annotations

import numpy as np
from skimage.morphology import remove_small_objects

from gslbench.datasets.buildings.building import SPECK_AREA_M2, Building, BuildingRoom
from gslbench.datasets.buildings.raster import raster_free_space, wall_geometry
from gslbench.datasets.errors import InputError

#: floor windows keep this many non-floor pixels around the room
PAD_PX = 3
DOORS = ("closed", "open")


def _window(building: Building, room: BuildingRoom, margin_px: int) -> tuple[slice, slice]:
    """The room's bounding box grown by ``margin_px`` (may extend past the image)."""
    return (
        slice(room.rows.start - margin_px, room.rows.stop + margin_px),
        slice(room.cols.start - margin_px, room.cols.stop + margin_px),
    )


def _crop(image: np.ndarray, rows: slice, cols: slice, fill: bool) -> np.ndarray:
    """``image[rows, cols]`` where the window may leave the image (outside is ``fill``)."""
    out = np.full((rows.stop - rows.start, cols.stop - cols.start), fill, dtype=bool)
    r0, r1 = max(rows.start, 0), min(rows.stop, image.shape[0])
    c0, c1 = max(cols.start, 0), min(cols.stop, image.shape[1])
    out[r0 - rows.start : r1 - rows.start, c0 - cols.start : c1 - cols.start] = image[r0:r1, c0:c1]
    return out


class BuildingRoomModel:
    """One room of a building prepared for :func:`gslbench.datasets.simulator.generate.simulate_run`.

    Parameters
    ----------
    building : Building
    room : BuildingRoom
    radius : float
        Robot radius in metres.
    doors : {"closed", "open"}
    furnished : bool
        Use ``furnished.png``'s furniture (module docstring).
    max_range : float
        Sonar range: how far around the room the open-door geometry reaches.

    Attributes
    ----------
    room : BuildingRoom
    geometry : RoomGeometry
        Walls the sonar sees.
    space : FreeSpace
        The robot's planning grid.
    """

    def __init__(self, building: Building, room: BuildingRoom, radius: float, doors: str = "closed",
                 furnished: bool = False, max_range: float = 10.7):
        if doors not in DOORS:
            raise InputError(f"doors = {doors!r}: must be one of {', '.join(DOORS)}")
        if furnished and building.furnished is None:
            raise InputError(f"{building.folder / 'furnished.png'}: missing; test_furniture = \"drawn\" needs it (or set test_furniture = \"none\")")
        self.room = room
        occ = building.map
        speck_px = int(round(SPECK_AREA_M2 / occ.resolution**2))
        rows, cols = _window(building, room, PAD_PX)
        floor = _crop(building.labels == room.label, rows, cols, False)
        if furnished:
            floor &= _crop(building.furnished, rows, cols, True)
        if doors == "closed":
            solid = ~floor
            s_rows, s_cols = rows, cols
        else:
            margin = PAD_PX + int(np.ceil(max_range / occ.resolution))
            s_rows, s_cols = _window(building, room, margin)
            solid = _crop(~occ.free(), s_rows, s_cols, True)
            if furnished:
                solid |= ~_crop(building.furnished, s_rows, s_cols, True)
        if speck_px > 1:
            solid = remove_small_objects(solid, max_size=speck_px - 1)
        self.geometry = wall_geometry(solid, occ, s_rows.start, s_cols.start)
        self.space = raster_free_space(floor, occ, rows.start, cols.start, radius)
        if len(self.space.cells) == 0:
            raise InputError(f"{room.name}: no free space for a robot of radius {radius:g} m; raise min_room_area_m2 to leave such rooms out")
