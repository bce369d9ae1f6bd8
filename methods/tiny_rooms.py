"""A tiny synthetic dataset for :func:`gslbench.methods.checks.check_method`.

Three empty rectangular rooms of clearly different sizes; in each, a robot with a 24-transducer
sonar ring turns in place and drives straight between random waypoints, firing every 0.5 m.
It is made here, from a few lines of geometry, and not by gslbench's simulator: the check must
not import the generator's ground-truth modules, and it only needs runs that a method can tell
apart, with the shape of real ones (points, dead-reckoned poses, the firing of each point).
"""

from __future__ import annotations

import numpy as np

from gslbench.datasets.dataset import Run
from gslbench.datasets.floor_plan import OccupancyMap

#: (width, height) of each room, metres
ROOM_SIZES = ((4.0, 3.0), (8.0, 3.5), (5.5, 6.5))
TRANSDUCERS = 24
FIRE_EVERY_M = 0.5
MARGIN_M = 0.5


def _ranges(x: float, y: float, angles: np.ndarray, width: float, height: float) -> np.ndarray:
    """Distance from (x, y) inside the rectangle [0, width] x [0, height] to its walls along each angle."""
    c, s = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (width - x) / c, np.where(c < 0, -x / c, np.inf))
        ty = np.where(s > 0, (height - y) / s, np.where(s < 0, -y / s, np.inf))
    return np.minimum(tx, ty)


def tiny_run(room: int, rng: np.random.Generator, legs: int = 3) -> Run:
    """One run in room ``room``: ``legs`` straight legs between random waypoints, in a shifted frame."""
    width, height = ROOM_SIZES[room]
    inside = lambda: rng.uniform([MARGIN_M, MARGIN_M], [width - MARGIN_M, height - MARGIN_M])  # noqa: E731
    position = inside()
    poses, points, point_pose = [], [], []
    for _ in range(legs):
        target = inside()
        heading = float(np.arctan2(*(target - position)[::-1]))
        steps = max(1, int(np.linalg.norm(target - position) // FIRE_EVERY_M))
        for k in range(steps + 1):
            x, y = position + (target - position) * k / steps
            angles = heading + 2 * np.pi * np.arange(TRANSDUCERS) / TRANSDUCERS
            r = _ranges(x, y, angles, width, height) * (1 + rng.normal(0, 0.01, TRANSDUCERS))
            points.append(np.column_stack([x + r * np.cos(angles), y + r * np.sin(angles)]))
            point_pose.append(np.full(TRANSDUCERS, len(poses)))
            poses.append((x, y, heading))
        position = target
    offset = rng.uniform(-3, 3, 2)  # the dead-reckoning frame is not the room's
    poses_dr = np.asarray(poses)
    poses_dr[:, :2] += offset
    return Run(points=np.concatenate(points) + offset, poses_dr=poses_dr, point_pose=np.concatenate(point_pose))


def tiny_rooms(seed: int = 0, train_per_room: int = 4, test_per_room: int = 2) -> tuple[list[Run], np.ndarray, list[Run], np.ndarray]:
    """Training runs, their labels, test runs, their labels (rooms 0, 1, 2), seeded."""
    rng = np.random.default_rng(seed)
    train = [(tiny_run(room, rng), room) for room in range(len(ROOM_SIZES)) for _ in range(train_per_room)]
    test = [(tiny_run(room, rng), room) for room in range(len(ROOM_SIZES)) for _ in range(test_per_room)]
    return ([r for r, _ in train], np.array([y for _, y in train]), [r for r, _ in test], np.array([y for _, y in test]))


def tiny_floor_plan(resolution: float = 0.05, gap_m: float = 1.0) -> OccupancyMap:
    """The three rooms' floor plan, side by side west to east, for methods that know it.

    Each room is free space inside its walls; its wall cells (one cell wide, around it) are the
    surfaces. Rooms are ``gap_m`` apart and from the map's edge, in the order of :data:`ROOM_SIZES`.
    """
    widths = [w for w, _ in ROOM_SIZES]
    n_rows = int(np.ceil((max(h for _, h in ROOM_SIZES) + 2 * gap_m) / resolution))
    n_cols = int(np.ceil((sum(widths) + gap_m * (len(ROOM_SIZES) + 1)) / resolution))
    room = np.full((n_rows, n_cols), -1, dtype=np.int64)
    x0 = gap_m
    for i, (width, height) in enumerate(ROOM_SIZES):
        c0, c1 = int(round(x0 / resolution)), int(round((x0 + width) / resolution))
        r0, r1 = int(round(gap_m / resolution)), int(round((gap_m + height) / resolution))
        room[r0:r1, c0:c1] = i
        x0 += width + gap_m
    free = room >= 0
    grown = free.copy()
    grown[1:] |= free[:-1]
    grown[:-1] |= free[1:]
    grown[:, 1:] |= grown[:, :-1].copy()
    grown[:, :-1] |= grown[:, 1:].copy()
    return OccupancyMap(free=free, surface=grown & ~free, room=room,
                        rooms=tuple(f"room-{i}" for i in range(len(ROOM_SIZES))), resolution=resolution)
