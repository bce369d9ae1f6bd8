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
