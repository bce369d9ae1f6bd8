"""A run as Monte Carlo localization reads it: odometry between firings, echoes in the robot frame.

Only what the robot knows: the dead-reckoned pose of every firing and the mapped points. The
robot turns in place, then drives straight (§2.2.2), so the step from one firing to the next is
Thrun's odometry triple (Probabilistic Robotics, table 5.6): a rotation, a translation and a
second rotation, with a *turn* (the start of a new leg) wherever the first rotation is not zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gslbench.datasets.dataset import Run

#: headings and distances below this are taken as no turn / no motion
EPS = 1e-9


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return np.mod(np.asarray(angle) + np.pi, 2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class Firings:
    """One run's odometry and echoes.

    Attributes
    ----------
    rot1, trans, rot2 : ndarray of shape (n_firings - 1,)
        The odometry step from firing t to t + 1 (radians, metres, radians).
    turned : ndarray of shape (n_firings - 1,), bool
        Whether step t starts with a turn (a new leg).
    echoes : ndarray of shape (n_points, 2)
        Every mapped point in the frame of the firing that made it (x forward, y left).
    offsets : ndarray of shape (n_firings + 1,), int64
        Firing t's echoes are ``echoes[offsets[t]:offsets[t + 1]]``.
    start_heading : float
        The dead-reckoned heading of the first firing (the robot's belief), radians.
    """

    rot1: np.ndarray
    trans: np.ndarray
    rot2: np.ndarray
    turned: np.ndarray
    echoes: np.ndarray
    offsets: np.ndarray
    start_heading: float

    @property
    def n_firings(self) -> int:
        """Number of firings."""
        return len(self.offsets) - 1


def firings(run: Run) -> Firings:
    """The odometry and robot-frame echoes of a run (module docstring)."""
    poses = np.asarray(run.poses_dr, dtype=np.float64).reshape(-1, 3)
    step = np.diff(poses[:, :2], axis=0)
    trans = np.hypot(step[:, 0], step[:, 1])
    moved = trans > EPS
    rot1 = np.where(moved, wrap(np.arctan2(step[:, 1], step[:, 0]) - poses[:-1, 2]), 0.0)
    rot2 = wrap(np.diff(poses[:, 2]) - rot1)
    turned = (np.abs(rot1) > EPS) | (~moved & (np.abs(rot2) > EPS))
    order = np.argsort(run.point_pose, kind="stable")
    which = np.asarray(run.point_pose)[order]
    points = np.asarray(run.points, dtype=np.float64).reshape(-1, 2)[order]
    pose = poses[which]
    rel = points - pose[:, :2]
    cos, sin = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    echoes = np.column_stack([cos * rel[:, 0] + sin * rel[:, 1], -sin * rel[:, 0] + cos * rel[:, 1]])
    offsets = np.searchsorted(which, np.arange(len(poses) + 1)).astype(np.int64)
    return Firings(rot1, trans, rot2, turned, echoes, offsets, float(poses[0, 2]) if len(poses) else 0.0)
