"""The floor plan of a room set: every room's occupancy grid, side by side in one frame."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from gslbench.datasets.floor_plan import OccupancyMap
from gslbench.datasets.rooms import Room
from gslbench.datasets.simulator.geometry import points_in_polygon


def room_set_floor_plan(rooms: list[Room], resolution: float = 0.05, gap_m: float = 1.0) -> OccupancyMap:
    """Rasterize a room set: room i is drawn at its own coordinates shifted east past room i - 1.

    Parameters
    ----------
    rooms : list of Room
        The room set, class order.
    resolution : float
        Cell size, metres.
    gap_m : float
        Occupied-free margin around and between the rooms, metres (no room touches another).

    Returns
    -------
    OccupancyMap
        Free cells (centre inside the boundary, outside every obstacle), their surfaces (the
        non-free cells next to a free one) and each free cell's room.
    """
    offsets = room_offsets(rooms, gap_m)
    spans = [room.boundary.max(axis=0) - room.boundary.min(axis=0) for room in rooms]
    n_rows = int(np.ceil((max(float(s[1]) for s in spans) + 2 * gap_m) / resolution))
    n_cols = int(np.ceil((sum(float(s[0]) for s in spans) + gap_m * (len(rooms) + 1)) / resolution))
    label = np.full((n_rows, n_cols), -1, dtype=np.int64)
    for i, room in enumerate(rooms):
        x_start = float(room.boundary[:, 0].min() + offsets[i, 0])
        cols = np.arange(int(np.floor(x_start / resolution)), min(int(np.ceil((x_start + spans[i][0]) / resolution)) + 1, n_cols))
        gx, gy = np.meshgrid((cols + 0.5) * resolution - offsets[i, 0], (np.arange(n_rows) + 0.5) * resolution - offsets[i, 1])
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        free = points_in_polygon(pts, room.boundary)
        for obstacle in room.obstacles:
            free &= ~points_in_polygon(pts, obstacle)
        block = label[:, cols]
        block[free.reshape(gx.shape)] = i
        label[:, cols] = block
    free = label >= 0
    surface = ~free & ndimage.binary_dilation(free, structure=np.ones((3, 3), dtype=bool))
    return OccupancyMap(free=free, surface=surface, room=label, rooms=tuple(r.name for r in rooms), resolution=resolution)


def room_offsets(rooms: list[Room], gap_m: float = 1.0) -> np.ndarray:
    """Where :func:`room_set_floor_plan` puts each room: the shift from room coordinates to the
    map's, shape (n_rooms, 2). For tests and figures (a method is never told)."""
    out, x_start = [], gap_m
    for room in rooms:
        low, high = room.boundary.min(axis=0), room.boundary.max(axis=0)
        out.append(np.array([x_start, gap_m]) - low)
        x_start += float(high[0] - low[0]) + gap_m
    return np.array(out)
