"""The floor plan a method may be given when it declares ``knows = {"floor_plan"}`` (issue 16).

An occupancy grid of the whole room set or building, in one frame: which cells are free space,
which are surfaces (walls, furniture edges: where sonar echoes come from), and which room each
free cell belongs to. Methods that know the floor plan are an upper reference, never mixed with
those that do not: the paper's methods only ever see the robot's own runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gslbench.datasets.errors import InputError


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """An occupancy grid with a room label per free cell.

    Cell ``(row, col)`` covers ``x in [x0 + col * resolution, x0 + (col + 1) * resolution)`` and
    ``y in [y0 + row * resolution, ...)``: row 0 is the south edge.

    Attributes
    ----------
    free : ndarray of shape (n_rows, n_cols), bool
        Free space (inside a room, outside its furniture).
    surface : ndarray of shape (n_rows, n_cols), bool
        Occupied cells that touch free space: walls and furniture edges.
    room : ndarray of shape (n_rows, n_cols), int64
        Index into :attr:`rooms` of each free cell's room; -1 elsewhere.
    rooms : tuple of str
        Room (class) names, label order.
    resolution : float
        Cell size, metres.
    origin : tuple of float
        ``(x0, y0)``, the south-west corner of cell (0, 0), metres.
    routes : frozenset of (int, int) or None
        The room graph (issue 23): the ordered pairs ``(a, b)`` of room indices such that a robot
        can drive from room ``a`` into room ``b`` through doors, passing no other room of
        :attr:`rooms` (a building's :meth:`~gslbench.datasets.buildings.graph.RoomGraph.routes`);
        ``None`` where the plan has no doors (a room set).
    """

    free: np.ndarray
    surface: np.ndarray
    room: np.ndarray
    rooms: tuple[str, ...]
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    routes: frozenset[tuple[int, int]] | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(n_rows, n_cols)``."""
        return self.free.shape

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row, column and inside-the-grid mask of points ``xy`` of shape (..., 2)."""
        col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        inside = (row >= 0) & (row < self.shape[0]) & (col >= 0) & (col < self.shape[1])
        return np.clip(row, 0, self.shape[0] - 1), np.clip(col, 0, self.shape[1] - 1), inside

    def room_of(self, xy: np.ndarray) -> np.ndarray:
        """Room index of each point (-1 off the free space), shape ``xy.shape[:-1]``."""
        row, col, inside = self.cells(xy)
        return np.where(inside, self.room[row, col], -1)


def check_floor_plan(method: str, floor_plan: object, labels: np.ndarray) -> OccupancyMap:
    """The floor plan handed to ``fit`` of a method that knows it, checked against its labels.

    Parameters
    ----------
    method : str
        The method's registered name (for the message).
    floor_plan : object
        What ``fit`` was given as ``floor_plan``.
    labels : ndarray
        The training labels, which must index ``floor_plan.rooms``.

    Raises
    ------
    InputError
        One line: no :class:`OccupancyMap`, or labels outside its rooms.
    """
    if not isinstance(floor_plan, OccupancyMap):
        raise InputError(f"fit: {method} knows the floor plan: give fit(X, y, floor_plan=OccupancyMap(...)); the harness "
                         "hands it to methods that declare knows = {'floor_plan'}")
    classes = np.unique(labels)
    if len(classes) == 0 or classes.min() < 0 or classes.max() >= len(floor_plan.rooms):
        raise InputError(f"fit: labels {classes.tolist()} must index the floor plan's {len(floor_plan.rooms)} rooms")
    return floor_plan
