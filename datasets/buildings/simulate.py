"""Simulating the robot in one room of a building: the room simulator's physics on a raster map.

The same kernels as the polygon rooms (:mod:`gslbench.datasets.simulator`): exploration with
the south-west leg (§4.1), the sonar ring and its echo model, the 6-sigma corruption and
dead-reckoned mapping (§2.2). Only the geometry comes from pixels (:mod:`.raster`):

* ``doors = "closed"``: the sonar sees the room's own outline in ``rooms.png`` (its door lines
  are walls);
* ``doors = "open"``: the sonar sees every non-free pixel of the occupancy map (ROS
  semantics: occupied or unknown) within ``max_range`` of the room, so it looks through
  doorways into the neighbouring rooms; the robot still explores only its own room;
* ``furnished = True`` (test sets of ``test_furniture = "drawn"`` or ``"generated"``): the
  furniture of :attr:`~.building.Building.furnished` (the non-floor pixels of ``furnished.png``,
  :data:`~.building.NEAR_WHITE`, or the building's furniture as :mod:`.furnish` moved, removed
  or generated it) is added to the walls the sonar sees and removed from the floor the robot may use.

Solid specks smaller than :data:`~.building.SPECK_AREA_M2` are ignored throughout.
"""

from __future__ import annotations

import numpy as np
from skimage.morphology import remove_small_objects

from gslbench.datasets.buildings.building import SPECK_AREA_M2, Building, BuildingRoom
from gslbench.datasets.buildings.spec import DOORS
from gslbench.datasets.buildings.raster import crop_geometry, raster_free_space, wall_geometry
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.sonar import RoomGeometry

#: floor windows keep this many non-floor pixels around the room
PAD_PX = 3


def _window(building: Building, room: BuildingRoom, margin_px: int) -> tuple[slice, slice]:
    """The room's bounding box grown by ``margin_px`` (may extend past the image)."""
    return (
        slice(room.rows.start - margin_px, room.rows.stop + margin_px),
        slice(room.cols.start - margin_px, room.cols.stop + margin_px),
    )


def _crop(image: np.ndarray, rows: slice, cols: slice, fill: bool | int) -> np.ndarray:
    """``image[rows, cols]`` where the window may leave the image (outside is ``fill``)."""
    out = np.full((rows.stop - rows.start, cols.stop - cols.start), fill, dtype=image.dtype)
    r0, r1 = max(rows.start, 0), min(rows.stop, image.shape[0])
    c0, c1 = max(cols.start, 0), min(cols.stop, image.shape[1])
    out[r0 - rows.start : r1 - rows.start, c0 - cols.start : c1 - cols.start] = image[r0:r1, c0:c1]
    return out


def open_walls(building: Building, furnished: bool = False) -> RoomGeometry:
    """Every wall of the occupancy map (non-free pixels, ROS semantics), for ``doors = "open"``.

    With ``furnished``, the furniture of ``furnished.png`` too. Outside the image counts as solid.
    """
    occ = building.map
    solid = ~occ.free()
    if furnished:
        solid |= ~building.furnished
    speck_px = int(round(SPECK_AREA_M2 / occ.resolution**2))
    if speck_px > 1:
        solid = remove_small_objects(solid, max_size=speck_px - 1)
    return wall_geometry(solid, occ, 0, 0)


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
        Use the building's furniture, :attr:`~.building.Building.furnished` (module docstring).
    max_range : float
        Sonar range: how far around the room the open-door geometry reaches.
    open_geometry : RoomGeometry, optional
        ``open_walls(building, furnished)``, when already computed for another room.

    Attributes
    ----------
    room : BuildingRoom
    geometry : RoomGeometry
        Walls the sonar sees.
    space : FreeSpace
        The robot's planning grid.
    """

    def __init__(self, building: Building, room: BuildingRoom, radius: float, doors: str = "closed",
                 furnished: bool = False, max_range: float = 10.7, open_geometry: RoomGeometry | None = None):
        if doors not in DOORS:
            raise InputError(f"doors = {doors!r}: must be one of {', '.join(DOORS)}")
        if furnished and building.furnished is None:
            raise InputError(f"{building.folder / 'furnished.png'}: missing; test_furniture = \"drawn\" needs it (or set test_furniture = \"none\")")
        self.room = room
        occ = building.map
        speck_px = int(round(SPECK_AREA_M2 / occ.resolution**2))
        rows, cols = _window(building, room, PAD_PX)
        floor = _crop(building.labels, rows, cols, 0) == room.label
        if furnished:
            floor &= _crop(building.furnished, rows, cols, True)
        if doors == "closed":
            solid = ~floor
            if speck_px > 1:
                solid = remove_small_objects(solid, max_size=speck_px - 1)
            self.geometry = wall_geometry(solid, occ, rows.start, cols.start)
        else:
            walls = open_walls(building, furnished) if open_geometry is None else open_geometry
            x0, y0 = occ.to_world(np.array([room.rows.stop - 0.5]), np.array([room.cols.start - 0.5]))[0]
            x1, y1 = occ.to_world(np.array([room.rows.start - 0.5]), np.array([room.cols.stop - 0.5]))[0]
            self.geometry = crop_geometry(walls, x0 - max_range, y0 - max_range, x1 + max_range, y1 + max_range)
        self.space = raster_free_space(floor, occ, rows.start, cols.start, radius)
        if len(self.space.cells) == 0:
            raise InputError(f"{room.name}: no free space for a robot of radius {radius:g} m; raise min_room_area_m2 to leave such rooms out")
