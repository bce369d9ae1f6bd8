"""Lookalike rooms: rooms whose free-space outlines match within a tolerance after a rigid motion.

Rows of same-size offices are the hard case of a real building (issue 13): their walls give
the same character, only furniture tells them apart. Two rooms are *lookalikes* when the
symmetric Hausdorff distance between their floor outlines (the closed-door walls of
:mod:`.raster`) is at most ``tolerance_m`` (default 0.10 m) after the best of these rigid
motions: centroids aligned, one outline rotated by the difference of the two principal-axis
angles plus k x 90 degrees (k = 0..3), as shapely measures it. Mirror images do not count (a
robot cannot tell a room from its mirror image only when it is symmetric, which a rotation
then finds too). Rooms whose areas differ by more than 10 % are not compared.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
from shapely import affinity
from shapely.geometry import Polygon

from gslbench.datasets.buildings.building import Building, BuildingRoom
from gslbench.datasets.buildings.raster import wall_polygons
from gslbench.datasets.buildings.simulate import PAD_PX, _crop, _window

TOLERANCE_M = 0.10
#: rooms whose floor areas differ by more than this fraction are not compared
AREA_RATIO = 0.10


def floor_outline(building: Building, room: BuildingRoom) -> Polygon:
    """The room's floor as a shapely polygon (largest outline; inner outlines as holes)."""
    rows, cols = _window(building, room, PAD_PX)
    floor = _crop(building.labels, rows, cols, 0) == room.label
    rings = sorted((Polygon(p) for p in wall_polygons(~floor, building.map, rows.start, cols.start)), key=lambda p: -p.area)
    outer = rings[0]
    holes = [r.exterior.coords for r in rings[1:] if outer.contains(r)]
    return Polygon(outer.exterior.coords, holes)


def _principal_angle(poly: Polygon) -> float:
    xy = np.asarray(poly.exterior.coords)[:-1]
    xy = xy - xy.mean(0)
    cov = xy.T @ xy
    return 0.5 * float(np.arctan2(2 * cov[0, 1], cov[0, 0] - cov[1, 1]))


def outline_distance(a: Polygon, b: Polygon) -> float:
    """Smallest symmetric Hausdorff distance between the outlines over the rigid motions (module docstring)."""
    ca, cb = a.centroid, b.centroid
    a0 = affinity.translate(a, -ca.x, -ca.y)
    b0 = affinity.translate(b, -cb.x, -cb.y)
    base = np.degrees(_principal_angle(a0) - _principal_angle(b0))
    best = np.inf
    for k in range(4):
        rotated = affinity.rotate(b0, base + 90.0 * k, origin=(0, 0))
        best = min(best, a0.boundary.hausdorff_distance(rotated.boundary))
    return float(best)


def translation_distance(a: Polygon, b: Polygon) -> float:
    """Symmetric Hausdorff distance between the outlines once their centroids coincide, without
    rotation (a robot that knows north cannot take a room for a turned copy of it)."""
    moved = affinity.translate(b, a.centroid.x - b.centroid.x, a.centroid.y - b.centroid.y)
    return float(a.boundary.hausdorff_distance(moved.boundary))


def close_pairs(outlines: Sequence[Polygon], tolerance_m: float,
                distance: Callable[[Polygon, Polygon], float] = outline_distance) -> list[tuple[int, int, float]]:
    """Every index pair ``(i, j)``, ``i < j``, of outlines within ``tolerance_m`` by ``distance``, with
    that distance; outlines whose areas differ by more than :data:`AREA_RATIO` are not compared."""
    pairs = []
    for i, a in enumerate(outlines):
        for j in range(i + 1, len(outlines)):
            b = outlines[j]
            if abs(a.area - b.area) > AREA_RATIO * max(a.area, b.area):
                continue
            d = distance(a, b)
            if d <= tolerance_m:
                pairs.append((i, j, d))
    return pairs


def lookalike_pairs(building: Building, tolerance_m: float = TOLERANCE_M) -> list[tuple[BuildingRoom, BuildingRoom, float]]:
    """Every pair of kept rooms of a building that look alike, with their outline distance."""
    outlines = [floor_outline(building, r) for r in building.rooms]
    return [(building.rooms[i], building.rooms[j], d) for i, j, d in close_pairs(outlines, tolerance_m)]


def lookalike_groups(pairs: list[tuple[BuildingRoom, BuildingRoom, float]]) -> list[list[BuildingRoom]]:
    """Rooms joined by lookalike pairs, as groups (connected components), each sorted by number."""
    parent: dict[int, int] = {}

    def find(n: int) -> int:
        while parent.setdefault(n, n) != n:
            n = parent[n]
        return n

    rooms = {}
    for a, b, _ in pairs:
        rooms[a.number], rooms[b.number] = a, b
        parent[find(a.number)] = find(b.number)
    groups: dict[int, list[BuildingRoom]] = {}
    for n, r in rooms.items():
        groups.setdefault(find(n), []).append(r)
    return sorted((sorted(g, key=lambda r: r.number) for g in groups.values()), key=lambda g: g[0].number)
