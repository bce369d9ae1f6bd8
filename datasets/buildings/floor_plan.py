"""The floor plan of a building dataset (issue 16): what a method that knows the floor plan gets.

One :class:`~gslbench.datasets.floor_plan.OccupancyMap` of the dataset's building(s), whose free
cells carry the class index of their room (``building/room-NN``, the dataset's class order), so
that ``room_of`` maps a particle to the dataset's classes. Which cells are surfaces and free
follows what the simulator's sonar saw (:mod:`gslbench.datasets.buildings.simulate`):

* ``doors = "closed"``: the room image's lines are walls. Free space is the floor of the
  classes (``rooms.png``'s kept rooms, after the speck rule); everything else is solid, and the
  surfaces are the solid cells next to a room's floor.
* ``doors = "open"``: free space is ``map.png``'s free cells (ROS semantics; unknown counts as
  solid, solid specks under :data:`~.building.SPECK_AREA_M2` are ignored, as the simulator does),
  so beams pass through doorways; the surfaces are ``map.png``'s solid cells next to free ones.
  A free cell outside every class (a corridor too large for the problem space, a doorway) has
  room -1.

**Rooms that are not classes** (regions under ``min_room_area_m2``, rooms larger than the
problem space): the robot is never there, so they are not where a particle may start. With
doors closed they are solid; with doors open their free cells stay free (the sonar sees into
them) but are labelled -1, and a particle filter draws its particles over the cells with a room
(``room >= 0``) only.

**Test furniture** (``test_furniture = "drawn"``): the plan is the unfurnished one, the plan a
user has; the furniture is what the robot meets and the plan does not show.

**Several buildings** (``per_building = false``): each building is placed east of the previous
one with a solid gap of ``gap_m`` around and between them (as
:func:`gslbench.datasets.rooms.floor_plan.room_set_floor_plan` does for rooms); the first
building keeps its world coordinates (``map.yaml``'s ``origin``), so that a single building's plan
lies in the frame of its runs.

**The room graph** (:attr:`~gslbench.datasets.floor_plan.OccupancyMap.routes`): the pairs of
classes that a drive of a tour can join (:meth:`~.graph.RoomGraph.routes` of each building, in class
indices), whatever ``doors`` says: the doors are the plan's, open or closed.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from skimage.morphology import remove_small_objects

from gslbench.datasets.buildings.building import SPECK_AREA_M2, Building
from gslbench.datasets.buildings.graph import room_graph
from gslbench.datasets.buildings.spec import DOORS
from gslbench.datasets.errors import InputError
from gslbench.datasets.floor_plan import OccupancyMap

#: solid margin around and between buildings, metres
GAP_M = 1.0


def building_rasters(building: Building, doors: str, first_class: int) -> tuple[np.ndarray, np.ndarray]:
    """One building's free cells and class indices, image order (row 0 = north).

    Parameters
    ----------
    building : Building
    doors : {"closed", "open"}
    first_class : int
        Class index of the building's first kept room (the rooms before it in the dataset).

    Returns
    -------
    free : ndarray of shape (rows, cols), bool
    room : ndarray of shape (rows, cols), int64
        Class index of every free cell of a kept room, -1 elsewhere.
    """
    if doors not in DOORS:
        raise InputError(f"doors = {doors!r}: must be one of {', '.join(DOORS)}")
    lookup = np.full(int(building.labels.max()) + 1, -1, dtype=np.int64)
    for i, room in enumerate(building.rooms):
        lookup[room.label] = first_class + i
    room = lookup[building.labels]
    if doors == "closed":
        free = room >= 0
    else:
        occ = building.map
        solid = ~occ.free()
        speck_px = int(round(SPECK_AREA_M2 / occ.resolution**2))
        if speck_px > 1:
            solid = remove_small_objects(solid, max_size=speck_px - 1)
        free = ~solid
        room = np.where(free, room, -1)
    return free, room


def building_routes(building: Building, first_class: int) -> set[tuple[int, int]]:
    """One building's room graph as class pairs ``(a, b)``: a drive can go from class ``a`` into ``b``.

    Parameters
    ----------
    building : Building
    first_class : int
        Class index of the building's first kept room.
    """
    index = {room.number: first_class + i for i, room in enumerate(building.rooms)}
    return {(index[a], index[b]) for a, b in room_graph(building).routes()}


def buildings_floor_plan(buildings: list[Building], doors: str, gap_m: float = GAP_M) -> OccupancyMap:
    """The floor plan of a building dataset (module docstring).

    Parameters
    ----------
    buildings : list of Building
        The dataset's buildings, class order (their kept rooms are the classes, in turn).
    doors : {"closed", "open"}
        What the sonar sees (module docstring).
    gap_m : float
        Solid margin around and between buildings, metres.

    Returns
    -------
    OccupancyMap
        Rows from the south, the first building at its world coordinates.

    Raises
    ------
    InputError
        No building, or buildings of different resolutions pooled into one plan.
    """
    if not buildings:
        raise InputError("buildings_floor_plan: no building; select at least one")
    resolution = buildings[0].map.resolution
    odd = [b for b in buildings if b.map.resolution != resolution]
    if odd:
        raise InputError(f"per_building = false: {odd[0].name} has resolution {odd[0].map.resolution:g} m but "
                         f"{buildings[0].name} {resolution:g} m; pool buildings of one resolution or set per_building = true")
    gap = int(np.ceil(gap_m / resolution))
    n_rows = max(b.map.shape[0] for b in buildings) + 2 * gap
    free_parts, room_parts = [np.zeros((n_rows, gap), dtype=bool)], [np.full((n_rows, gap), -1, dtype=np.int64)]
    first_class = 0
    routes: set[tuple[int, int]] = set()
    for b in buildings:
        free, room = building_rasters(b, doors, first_class)
        routes |= building_routes(b, first_class)
        first_class += len(b.rooms)
        rows, cols = free.shape
        # flip to rows from the south; the building sits on the south gap, padded to the tallest
        block_free = np.zeros((n_rows, cols + gap), dtype=bool)
        block_room = np.full((n_rows, cols + gap), -1, dtype=np.int64)
        block_free[gap : gap + rows, :cols] = free[::-1]
        block_room[gap : gap + rows, :cols] = room[::-1]
        free_parts.append(block_free)
        room_parts.append(block_room)
    free = np.hstack(free_parts)
    room = np.hstack(room_parts)
    surface = ~free & ndimage.binary_dilation(free, structure=np.ones((3, 3), dtype=bool))
    origin = buildings[0].map.origin
    names = tuple(r.name for b in buildings for r in b.rooms)
    return OccupancyMap(free=free, surface=surface, room=room, rooms=names, resolution=resolution,
                        origin=(origin[0] - gap * resolution, origin[1] - gap * resolution), routes=frozenset(routes))
