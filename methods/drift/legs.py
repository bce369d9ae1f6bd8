"""Legs of a run and their re-mapping under per-turn heading corrections (the drift model).

The robot turns in place, then drives straight (paper §2.2.2): every turn adds a heading error,
every straight leg carries the heading of the turn before it. A run's dead-reckoned poses
therefore split into *legs*, maximal blocks of consecutive firings with the same dead-reckoned
heading. The *pivot* of leg ``l > 0`` is where the robot turned: the dead-reckoned position of
the last firing before the heading changed (leg 0's pivot is the first firing).

Correcting the heading error of turn ``l`` by ``delta_l`` rotates everything mapped after that
turn -- the later poses and the points they made -- about the pivot. Because every point lies on
its transducer axis at the sensed range from its firing's pose (§2.2), rotating the pose and the
point together is exactly re-mapping the recorded range with the corrected pose; no floor plan
is needed. Each leg's points thus move by one rigid transform, the composition of the
corrections of every turn up to it (:func:`chain_transforms`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gslbench.datasets.dataset import Run

#: heading changes smaller than this (radians) between two firings are not turns
TURN_EPS_RAD = 1e-6


@dataclass(frozen=True)
class Legs:
    """A run's points grouped by leg.

    Attributes
    ----------
    points : ndarray of shape (n_points, 2)
        The run's mapped points, sorted by leg (stable: firing order within a leg).
    starts : ndarray of shape (n_legs + 1,), int64
        Leg ``l``'s points are ``points[starts[l]:starts[l + 1]]``.
    pivots : ndarray of shape (n_legs, 2)
        Dead-reckoned position where each leg's turn happened.
    """

    points: np.ndarray
    starts: np.ndarray
    pivots: np.ndarray

    @property
    def n_legs(self) -> int:
        """Number of legs."""
        return len(self.pivots)


def split_legs(run: Run) -> Legs:
    """Group a run's points by leg (module docstring).

    Parameters
    ----------
    run : Run
        Mapped points, dead-reckoned poses and the firing of each point; never the true poses.

    Returns
    -------
    Legs
        Legs with no point are kept (their pivots still chain the later legs).
    """
    poses = np.asarray(run.poses_dr, dtype=np.float64).reshape(-1, 3)
    points = np.asarray(run.points, dtype=np.float64).reshape(-1, 2)
    if len(poses) == 0:
        return Legs(points.copy(), np.array([0, len(points)], dtype=np.int64), np.zeros((1, 2)))
    dh = np.angle(np.exp(1j * np.diff(poses[:, 2])))
    first = np.concatenate([[0], np.flatnonzero(np.abs(dh) > TURN_EPS_RAD) + 1])
    leg_of_firing = np.cumsum(np.isin(np.arange(len(poses)), first)) - 1
    pivots = poses[np.maximum(first - 1, 0), :2]
    leg_of_point = leg_of_firing[np.asarray(run.point_pose, dtype=np.int64)]
    order = np.argsort(leg_of_point, kind="stable")
    starts = np.searchsorted(leg_of_point[order], np.arange(len(first) + 1)).astype(np.int64)
    return Legs(points[order], starts, pivots)


def chain_transforms(pivots: np.ndarray, deltas: np.ndarray, base: np.ndarray) -> np.ndarray:
    """The rigid transform of every leg after per-turn heading corrections.

    Parameters
    ----------
    pivots : ndarray of shape (n_legs, 2)
        Dead-reckoned pivot of each leg.
    deltas : ndarray of shape (n_legs,)
        Correction (radians) of each leg's turn; ``deltas[0]`` rotates the whole run about
        its first pivot.
    base : ndarray of shape (3,)
        A transform ``(angle, tx, ty)`` applied to the whole run after the corrections.

    Returns
    -------
    ndarray of shape (n_legs, 3)
        ``(angle, tx, ty)`` per leg: a dead-reckoned point ``p`` of leg ``l`` maps to
        ``R(angle) p + (tx, ty)``.
    """
    out = np.empty((len(pivots), 3))
    a, tx, ty = base
    for leg in range(len(pivots)):
        # T_l(p) = T_{l-1}(R(d) (p - q) + q): angle adds, the pivot q stays where T_{l-1} puts it
        qx, qy = pivots[leg]
        c, s = np.cos(a), np.sin(a)
        mqx, mqy = c * qx - s * qy + tx, s * qx + c * qy + ty
        a = a + deltas[leg]
        c, s = np.cos(a), np.sin(a)
        tx, ty = mqx - (c * qx - s * qy), mqy - (s * qx + c * qy)
        out[leg] = a, tx, ty
    return out


def apply_transforms(legs: Legs, transforms: np.ndarray) -> np.ndarray:
    """Every point of ``legs`` moved by its leg's transform, shape (n_points, 2), leg order."""
    counts = np.diff(legs.starts)
    per_point = np.repeat(transforms, counts, axis=0)
    c, s = np.cos(per_point[:, 0]), np.sin(per_point[:, 0])
    x, y = legs.points[:, 0], legs.points[:, 1]
    return np.column_stack([c * x - s * y + per_point[:, 1], s * x + c * y + per_point[:, 2]])


def thin_legs(legs: Legs, max_points: int) -> Legs:
    """Every k-th point of each leg (from its first), k the smallest stride with ceil(n / k) <= ``max_points``."""
    n = len(legs.points)
    stride = max(1, -(-n // max_points)) if max_points > 0 else 1
    if stride == 1:
        return legs
    idx = [np.arange(legs.starts[leg], legs.starts[leg + 1], stride) for leg in range(legs.n_legs)]
    counts = np.array([len(k) for k in idx], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return Legs(legs.points[np.concatenate(idx)], starts, legs.pivots)
