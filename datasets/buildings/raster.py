"""Occupancy rasters turned into what the room simulator uses: wall segments and free space.

* **Walls for the sonar kernel.** The reflecting pixels of a window of the map are traced with
  scikit-image's ``find_contours`` at level 0.5 (the contour runs midway between a floor pixel
  and a wall pixel, i.e. on the pixel edge) and each closed contour is simplified with shapely
  (Douglas-Peucker, tolerance :data:`SIMPLIFY_PX` pixels), which straightens the pixel
  staircase of a slanted wall. The polygons feed :class:`~gslbench.datasets.simulator.sonar.RoomGeometry`
  unchanged: the same kernel, the same echo model (specular edges with the incidence cut-off,
  corner echoes from every vertex) as the polygon rooms.
* **The robot's free space.** The planning grid of :mod:`gslbench.datasets.simulator.cspace`
  (0.1 m cells), built from the floor mask with a Euclidean distance transform: a cell is free
  when each of its pixels is at least ``radius + cell * sqrt(2) / 2 + pixel * sqrt(2) / 2``
  from the nearest non-floor pixel centre, so its whole square is at least ``radius`` from the
  floor's edge (conservative, as the polygon grid), and only the largest connected free region
  is kept.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt
from shapely.geometry import Polygon
from skimage.measure import find_contours, label

from gslbench.datasets.buildings.maps import OccupancyMap
from gslbench.datasets.simulator.cspace import CELL_M, FreeSpace
from gslbench.datasets.simulator.geometry import signed_area
from gslbench.datasets.simulator.sonar import RoomGeometry

#: Douglas-Peucker tolerance of the wall contours, in pixels (one pixel: within the grid's error)
SIMPLIFY_PX = 1.0


def wall_polygons(solid: np.ndarray, occupancy: OccupancyMap, row0: int, col0: int) -> list[np.ndarray]:
    """Closed wall outlines of a window of solid (reflecting) pixels, in world metres.

    Parameters
    ----------
    solid : ndarray of shape (rows, cols), bool
        The window's reflecting pixels; everything outside the window counts as solid.
    occupancy : OccupancyMap
        Gives resolution and origin.
    row0, col0 : int
        The window's top-left pixel in the map image.

    Returns
    -------
    list of ndarray of shape (n_i, 2)
        Simple polygons (vertex order as traced), at least 3 vertices each.
    """
    padded = np.pad(solid, 1, constant_values=True).astype(np.float64)
    tolerance = SIMPLIFY_PX * occupancy.resolution
    polygons = []
    for contour in find_contours(padded, 0.5):
        if len(contour) < 4:
            continue
        xy = occupancy.to_world(contour[:, 0] + row0 - 1, contour[:, 1] + col0 - 1)
        ring = Polygon(xy).exterior.simplify(tolerance, preserve_topology=True)
        coords = np.asarray(ring.coords)[:-1]
        if len(coords) < 3 or abs(signed_area(coords)) < 1e-12:
            continue
        polygons.append(_drop_repeats(coords))
    return [p for p in polygons if len(p) >= 3]


def _drop_repeats(coords: np.ndarray) -> np.ndarray:
    step = np.hypot(*(np.roll(coords, -1, axis=0) - coords).T)
    return coords[step > 1e-9]


def wall_geometry(solid: np.ndarray, occupancy: OccupancyMap, row0: int, col0: int) -> RoomGeometry:
    """:func:`wall_polygons` as the sonar kernel's geometry."""
    return RoomGeometry.from_polygons(wall_polygons(solid, occupancy, row0, col0))


def crop_geometry(geometry: RoomGeometry, x0: float, y0: float, x1: float, y1: float) -> RoomGeometry:
    """The edges of ``geometry`` whose bounding box meets the box [x0, x1] x [y0, y1], and their corners."""
    segs = geometry.segs
    keep = (
        (np.maximum(segs[:, 0], segs[:, 2]) >= x0) & (np.minimum(segs[:, 0], segs[:, 2]) <= x1)
        & (np.maximum(segs[:, 1], segs[:, 3]) >= y0) & (np.minimum(segs[:, 1], segs[:, 3]) <= y1)
    )
    seg_vertex = geometry.seg_vertex[keep]
    used = np.unique(seg_vertex)
    index = np.full(len(geometry.verts), -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    return RoomGeometry(segs[keep], geometry.normals[keep], index[seg_vertex], geometry.verts[used])


def raster_free_space(floor: np.ndarray, occupancy: OccupancyMap, row0: int, col0: int, radius: float) -> FreeSpace:
    """The robot's planning grid from a window's floor pixels (module docstring).

    Parameters
    ----------
    floor : ndarray of shape (rows, cols), bool
        Floor pixels the robot may stand on; the window's border must not be floor.
    occupancy : OccupancyMap
    row0, col0 : int
        The window's top-left pixel in the map image.
    radius : float
        Robot radius in metres.
    """
    res = occupancy.resolution
    clearance = radius + CELL_M * np.sqrt(0.5) + res * np.sqrt(2.0)
    clear = distance_transform_edt(np.pad(floor, 1))[1:-1, 1:-1] * res >= clearance
    rows, cols = floor.shape
    x0 = occupancy.origin[0] + col0 * res  # the window's south-west corner
    y0 = occupancy.origin[1] + (occupancy.shape[0] - row0 - rows) * res
    nx, ny = int(np.ceil(cols * res / CELL_M)), int(np.ceil(rows * res / CELL_M))
    # each cell takes the pixel under its centre (row i of the grid counts from the south)
    col = np.minimum(((np.arange(nx) + 0.5) * CELL_M / res).astype(np.int64), cols - 1)
    row = rows - 1 - np.minimum(((np.arange(ny) + 0.5) * CELL_M / res).astype(np.int64), rows - 1)
    free = clear[np.ix_(row, col)]
    lab = label(free, connectivity=1)
    if lab.max() == 0:
        largest = np.zeros_like(free)
    else:
        largest = lab == (np.argmax(np.bincount(lab.ravel())[1:]) + 1)
    return FreeSpace(largest, np.flatnonzero(largest.ravel()), float(x0), float(y0), CELL_M)
