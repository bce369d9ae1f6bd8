"""The furniture a building's test sets see: drawn or generated, then moved or removed (issue 24).

Training sets never see furniture (:mod:`.simulate`); this module only decides which floor
pixels the furniture of the test sets covers, as the floor mask :attr:`~.building.Building.furnished`
of a copy of the building. The rules:

* **Objects.** A furniture *object* is one 8-connected component of the furniture pixels:
  with ``test_furniture = "drawn"``, the map's floor (pixels the occupancy map calls free, or
  that ``rooms.png`` puts in a room) that is not floor in ``furnished.png``; with
  ``"generated"``, the rectangles of :func:`generated_objects`. An object belongs to the room
  most of its pixels lie in (room label 0: outside every room).
* **Generated furniture** (maps without ``furnished.png``): per kept room, one rectangle per
  :data:`AREA_PER_OBJECT_M2` of floor (rounded down), ``LENGTH_M`` along the wall by
  ``DEPTH_M`` deep (uniform in those ranges), one long side against a wall (at least
  :data:`AGAINST_WALL` of the pixels beyond it are wall: not free in the occupancy map and not a
  door line). A rectangle lies on its room's floor (the object is its floor pixels, at least
  :data:`ON_FLOOR` of it: a scanned wall is rarely straight), at least :data:`DOOR_CLEARANCE_M` from every
  door line (a pixel of no room that the occupancy map calls free: the doorways of ``rooms.png``),
  :data:`~gslbench.datasets.simulator.furniture.MIN_GAP_M` clear of the other rectangles, and
  does not split the robot's free space (the pixels at the planner's clearance from the floor's
  edge, :mod:`.raster`) into more 4-connected parts than the room had without it. A rectangle that
  fails is redrawn, up to :data:`TRIES` times, then left out. The draws of a room come from the
  dataset seed and the room's name only (:func:`furniture_rng`): the same in every dataset of
  that seed, whatever the other rooms.
* **Moved and removed** (``test_furniture_shift_m``, ``test_furniture_remove``: the room
  simulator's furniture axes, :func:`gslbench.datasets.simulator.furniture.change_furniture`):
  each object is removed with probability ``remove``, else translated by an offset drawn
  uniformly in the disc of radius ``shift_m`` (rounded to whole pixels). A shift is kept only if
  the moved object lies on its own room's floor (so it stays in the building's free space) and
  :data:`~gslbench.datasets.simulator.furniture.MIN_GAP_M` clear of the other objects; else it is
  redrawn, up to :data:`~gslbench.datasets.simulator.furniture.TRIES` times, then the object stays
  put. An object outside every room (room 0: in ``furnished.png`` mostly walls drawn a pixel
  thicker than the map's, or door lines) is never moved, only removed. Objects are processed in labelling order (generated ones in room order). The furniture is
  rearranged once per building and seed (every test set of the building sees the same
  arrangement), from the building's test-split stream (:func:`furniture_rng`); training sets
  draw nothing.
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation, distance_transform_edt
from skimage.measure import label

from gslbench.datasets.buildings.building import Building, BuildingRoom
from gslbench.datasets.buildings.simulate import _crop, _window
from gslbench.datasets.simulator.cspace import CELL_M
from gslbench.datasets.simulator.furniture import MIN_GAP_M, TRIES as SHIFT_TRIES
from gslbench.datasets.simulator.generate import SPLIT_IDS

#: generated furniture: one rectangle per this much floor (m^2, rounded down)
AREA_PER_OBJECT_M2 = 8.0
#: generated rectangles: length along the wall and depth, uniform in these ranges (metres)
LENGTH_M = (0.6, 2.0)
DEPTH_M = (0.4, 0.9)
#: generated rectangles keep at least this distance from every door line (metres)
DOOR_CLEARANCE_M = 0.8
#: fraction of the pixels beyond a generated rectangle's back side that must be wall
AGAINST_WALL = 0.8
#: fraction of a generated rectangle that must lie on its room's floor (the object is that part)
ON_FLOOR = 0.75
#: placements tried per generated rectangle before it is left out
TRIES = 100
#: what a key is drawn for (:func:`furniture_rng`)
ARRANGE, GENERATE = 1, 2


@dataclass(frozen=True)
class FurnitureObject:
    """One piece of furniture: its pixels and its room.

    Attributes
    ----------
    rows, cols : ndarray of int
        Its pixels in the map image.
    room : int
        The room label most of its pixels lie in (0: none).
    """

    rows: np.ndarray
    cols: np.ndarray
    room: int


def furniture_rng(seed: int, name: str, purpose: int) -> np.random.Generator:
    """The test split's generator of a building or room ``name`` for ``purpose`` (:data:`ARRANGE`, :data:`GENERATE`).

    ``numpy.random.SeedSequence([seed, test split, crc32(name), purpose, 1])``: five words, so
    never the entropy of a set's streams (:func:`~gslbench.datasets.simulator.corruption.stream_keys`, four words).
    """
    return np.random.default_rng(np.random.SeedSequence([seed, SPLIT_IDS["test"], zlib.crc32(name.encode()), purpose, 1]))


def map_floor(building: Building) -> np.ndarray:
    """The map's floor: free in the occupancy map, or in a room of ``rooms.png``."""
    return building.map.free() | (building.labels > 0)


def _objects(mask: np.ndarray, labels: np.ndarray) -> list[FurnitureObject]:
    """The 8-connected components of ``mask``, in labelling order, each with its room."""
    components = label(mask, connectivity=2)
    order = np.argsort(components.ravel(), kind="stable")
    bounds = np.searchsorted(components.ravel()[order], np.arange(1, components.max() + 2))
    out = []
    for k in range(components.max()):
        flat = order[bounds[k] : bounds[k + 1]]
        rows, cols = np.unravel_index(flat, mask.shape)
        rooms = labels[rows, cols]
        inside = rooms[rooms > 0]
        out.append(FurnitureObject(rows, cols, int(np.bincount(inside).argmax()) if len(inside) else 0))
    return out


def drawn_objects(building: Building) -> list[FurnitureObject]:
    """The objects of ``furnished.png`` (module docstring); none when the folder has no ``furnished.png``."""
    if building.furnished is None:
        return []
    return _objects(map_floor(building) & ~building.furnished, building.labels)


def _parts(floor: np.ndarray, clearance_px: float) -> int:
    """4-connected parts of the pixels at least ``clearance_px`` from the floor's edge."""
    return int(label(distance_transform_edt(np.pad(floor, 1))[1:-1, 1:-1] >= clearance_px, connectivity=1).max())


def _room_rectangles(building: Building, room: BuildingRoom, radius: float, rng: np.random.Generator) -> list[FurnitureObject]:
    """The generated rectangles of one room (module docstring)."""
    res = building.map.resolution
    pad = int(np.ceil(DOOR_CLEARANCE_M / res)) + 2
    window = _window(building, room, pad)
    r0, c0 = window[0].start, window[1].start
    labels = _crop(building.labels, *window, 0)
    free = _crop(building.map.free(), *window, False)
    h, w = labels.shape
    floor = labels == room.label
    door = (labels == 0) & free
    wall = ~floor & ~door
    near_door = distance_transform_edt(~door) * res < DOOR_CLEARANCE_M
    gap = int(np.ceil(MIN_GAP_M / res))
    clearance_px = (radius + CELL_M * np.sqrt(0.5)) / res + np.sqrt(2.0)
    parts = _parts(floor, clearance_px)
    # anchors: floor pixels with a wall pixel on a side (direction: towards the wall)
    steps = ((-1, 0), (1, 0), (0, -1), (0, 1))
    anchors = [(r, c, d) for d, (dr, dc) in enumerate(steps)
               for r, c in zip(*np.nonzero(floor & np.roll(wall, (-dr, -dc), axis=(0, 1))))]
    covered = np.zeros_like(floor)  # the rectangles placed
    taken = np.zeros_like(floor)  # and their gap zones
    out: list[FurnitureObject] = []
    if not anchors:
        return out
    for _ in range(int(room.area_m2 // AREA_PER_OBJECT_M2)):
        for _ in range(TRIES):
            r, c, d = anchors[int(rng.integers(len(anchors)))]
            length = int(round(rng.uniform(*LENGTH_M) / res))
            depth = int(round(rng.uniform(*DEPTH_M) / res))
            dr, dc = steps[d]
            if dr:  # wall to the north or south: the rectangle runs west-east
                rows = np.arange(r, r - dr * depth, -dr)
                cols = np.arange(c - length // 2, c - length // 2 + length)
                back = (np.full(len(cols), r + dr), cols)
            else:
                rows = np.arange(r - length // 2, r - length // 2 + length)
                cols = np.arange(c, c - dc * depth, -dc)
                back = (rows, np.full(len(rows), c + dc))
            if rows.min() < 0 or cols.min() < 0 or rows.max() >= h or cols.max() >= w:
                continue
            box = np.zeros_like(floor)
            box[np.ix_(rows, cols)] = True
            box &= floor
            if box.sum() < ON_FLOOR * length * depth or near_door[box].any() or taken[box].any() or wall[back].mean() < AGAINST_WALL:
                continue
            if _parts(floor & ~box & ~covered, clearance_px) != parts:
                continue
            covered |= box
            taken |= binary_dilation(box, np.ones((3, 3), bool), iterations=gap) if gap else box
            rr, cc = np.nonzero(box)
            out.append(FurnitureObject(rr + r0, cc + c0, room.label))
            break
    return out


def generated_objects(building: Building, seed: int, radius: float) -> list[FurnitureObject]:
    """The generated furniture of every kept room, in room order (module docstring).

    Parameters
    ----------
    building : Building
    seed : int
        The dataset seed.
    radius : float
        Robot radius in metres (the free space a rectangle must not split).

    Returns
    -------
    list of FurnitureObject
        The rectangles placed, room by room (a room's draw depends only on the seed and its name).
    """
    return [o for room in building.rooms for o in _room_rectangles(building, room, radius, furniture_rng(seed, room.name, GENERATE))]


def arrange(objects: list[FurnitureObject], building: Building, shift_m: float, remove_p: float,
            rng: np.random.Generator) -> list[FurnitureObject]:
    """The objects with each one removed with probability ``remove_p``, else moved (module docstring)."""
    kept = [o for o in objects if not rng.random() < remove_p] if remove_p > 0 else list(objects)
    if shift_m == 0 or not kept:
        return kept
    res = building.map.resolution
    floor = map_floor(building)
    height, width = floor.shape
    gap = int(np.ceil(MIN_GAP_M / res))
    # taken[p]: how many objects' gap zones (the object grown by the gap) cover pixel p
    taken = np.zeros(floor.shape, np.int32)

    def zone(rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r0, c0 = rows.min() - gap, cols.min() - gap
        box = np.zeros((rows.max() - r0 + gap + 1, cols.max() - c0 + gap + 1), bool)
        box[rows - r0, cols - c0] = True
        zr, zc = np.nonzero(binary_dilation(box, np.ones((3, 3), bool), iterations=gap) if gap else box)
        zr, zc = zr + r0, zc + c0
        inside = (zr >= 0) & (zc >= 0) & (zr < height) & (zc < width)
        return zr[inside], zc[inside]

    zones = [zone(o.rows, o.cols) for o in kept]
    for zr, zc in zones:
        np.add.at(taken, (zr, zc), 1)
    placed = []
    for obj, (zr, zc) in zip(kept, zones):
        np.add.at(taken, (zr, zc), -1)
        chosen = obj
        for _ in range(SHIFT_TRIES if obj.room else 0):  # outside every room: stays put
            r, a = shift_m * np.sqrt(rng.random()), 2 * np.pi * rng.random()
            rows = obj.rows - int(round(r * np.sin(a) / res))  # rows run north to south
            cols = obj.cols + int(round(r * np.cos(a) / res))
            if rows.min() < 0 or cols.min() < 0 or rows.max() >= height or cols.max() >= width:
                continue
            on_floor = floor[rows, cols] & (building.labels[rows, cols] == obj.room)
            if on_floor.all() and not taken[rows, cols].any():
                chosen = dataclasses.replace(obj, rows=rows, cols=cols)
                break
        np.add.at(taken, zone(chosen.rows, chosen.cols), 1)
        placed.append(chosen)
    return placed


def furnished_building(building: Building, furniture: str, seed: int, radius: float, shift_m: float = 0.0,
                       remove_p: float = 0.0) -> Building:
    """The building as its furnished sets see it: :attr:`~.building.Building.furnished` set to the floor
    left by the furniture (module docstring).

    Parameters
    ----------
    building : Building
    furniture : {"drawn", "generated"}
    seed : int
        The dataset seed.
    radius : float
        Robot radius in metres (generated furniture).
    shift_m, remove_p : float
        ``test_furniture_shift_m`` and ``test_furniture_remove``.

    Returns
    -------
    Building
        ``building`` itself for drawn furniture left as drawn (or no ``furnished.png``: the
        simulator refuses it); else a copy.
    """
    if furniture == "drawn" and (building.furnished is None or (shift_m == 0 and remove_p == 0)):
        return building
    objects = drawn_objects(building) if furniture == "drawn" else generated_objects(building, seed, radius)
    objects = arrange(objects, building, shift_m, remove_p, furniture_rng(seed, building.name, ARRANGE))
    floor = np.ones(building.map.shape, bool)
    for o in objects:
        floor[o.rows, o.cols] = False
    return dataclasses.replace(building, furnished=floor)
