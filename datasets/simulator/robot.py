"""Robot motion, exploration and dead reckoning (paper §2.2.2 and §4.1).

The robot is a disc that turns in place, then drives straight. Its controller (the
simulator's stand-in for the robot's obstacle avoidance) chooses each motion so that the
*actual* move stays in free space (:mod:`gslbench.datasets.simulator.cspace`). The corruption is what makes the
actual motion differ from the commanded one (§2.2.2): a commanded turn ``a`` is executed as
``a + e_r`` and a commanded leg ``L`` as ``L * (1 + e_t)``; dead reckoning integrates the
commands. We draw ``e_r`` and ``e_t`` first and solve for the command that produces the planned
actual move, which is the same process seen from the other side and keeps the actual
trajectory collision free. Translation corruption is drawn once per straight leg (between two
stops), rotation corruption once per turn.

§2.2.2 does not say whether a turn's error stays in the heading. ``rotation_error`` picks the
reading (:data:`ROTATION_ERROR_MODES`): ``"accumulate"`` (the default) keeps every turn's error
in the believed heading, so errors add up over the run; ``"per_leg"`` gives each leg a fresh
heading error (the turn's draw) that the next turn replaces; ``"per_run"`` gives the whole run
one heading error (draw 0 of the turn stream), from its first firing on.

Exploration (§4.1): ``waypoints`` random goals in the robot's free region, each at least
``min_leg_m`` from the previous position, with one *south-west leg* inserted at a random place
in the sequence. The south-west leg drives to the free cell with the smallest ``x + y`` in the
frame the robot *believes* in (dead reckoning): the believed frame is the actual one rotated by
the current heading error, so the target moves as the robot gets disoriented. Because the
turns of that leg add error on the way, the target is recomputed on arrival and the robot
drives again until it stands within ``SW_TOLERANCE_M`` of the current believed south-west
extreme (at most ``SW_ROUNDS`` rounds). The ring fires at the start, every ``fire_every_m``
of odometer distance, and at every stop.
"""

from __future__ import annotations

import numba
import numpy as np

from gslbench.datasets.simulator.corruption import LEG, PATH, START, TURN, six_sigma, stream_uniform
from gslbench.datasets.simulator.cspace import astar_workspace, plan

#: the south-west leg ends within this distance of the believed south-west free cell
SW_TOLERANCE_M = 0.3
#: at most this many south-west rounds (each one re-aims after the drift of the last)
SW_ROUNDS = 4
#: draws tried to find a waypoint at least ``min_leg_m`` away
_WAYPOINT_TRIES = 64
#: firings per run before the simulator refuses the exploration as runaway
MAX_FIRINGS = 20000
#: readings of §2.2.2's rotation corruption, by the integer code the kernels take
ROTATION_ERROR_MODES = {"accumulate": 0, "per_leg": 1, "per_run": 2}
_ACCUMULATE, _PER_LEG = 0, 1


@numba.njit(cache=True)
def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@numba.njit(cache=True)
def _random_point(free, cells, x0, y0, h, key, draw):
    """A uniform point of a uniformly chosen free cell (draws ``draw .. draw + 2`` of ``key``)."""
    nx = free.shape[1]
    c = cells[min(len(cells) - 1, int(stream_uniform(key, draw) * len(cells)))]
    px = x0 + (c % nx + stream_uniform(key, draw + 1)) * h
    py = y0 + (c // nx + stream_uniform(key, draw + 2)) * h
    return px, py


@numba.njit(cache=True)
def _believed_sw(free, cells, x0, y0, h, delta):
    """The free-cell centre with the smallest believed x + y, for heading error ``delta``.

    A true point p maps to the believed frame by a rotation of ``delta`` (plus a shift), so the
    believed x + y of p is ``p . (cos d + sin d, cos d - sin d)`` up to a constant.
    """
    nx = free.shape[1]
    ux, uy = np.cos(delta) + np.sin(delta), np.cos(delta) - np.sin(delta)
    best, bx, by = np.inf, 0.0, 0.0
    for c in cells:
        px = x0 + (c % nx + 0.5) * h
        py = y0 + (c // nx + 0.5) * h
        v = px * ux + py * uy
        if v < best:
            best, bx, by = v, px, py
    return bx, by


@numba.njit(cache=True)
def _drive(free, x0, y0, h, tx, ty, st, cnt, true, dr, kt, kl, fire_every, c_rot, c_trans, work, mode, base):
    """Drive from the current actual pose to (tx, ty) along a planned collision-free polyline.

    ``st`` = [x, y, heading] actual then [x, y, heading] dead-reckoned; ``cnt`` = [firings,
    turns, legs]. Both are updated in place; every stop and every ``fire_every`` of odometer
    distance appends a firing to ``true`` / ``dr``. ``mode`` is a :data:`ROTATION_ERROR_MODES`
    code; ``base`` is the believed-minus-actual heading that does not come from turns (the start
    error, plus the run's error in ``"per_run"``).
    """
    path = plan(free, x0, y0, h, st[0], st[1], tx, ty, work)
    for s in range(1, len(path)):
        ax, ay = path[s, 0] - st[0], path[s, 1] - st[1]
        la = np.hypot(ax, ay)
        if la < 1e-9:
            continue
        # turn in place (§2.2.2): actual = commanded + e_r; dead reckoning adds the command
        heading = np.arctan2(ay, ax)
        turn = _wrap(heading - st[2])
        if turn != 0.0:  # a straight continuation is no turn and gets no error
            if mode == _ACCUMULATE:
                st[5] = _wrap(st[5] + turn - six_sigma(c_rot, kt, cnt[1]))
            elif mode == _PER_LEG:  # this turn's error replaces the last one's
                st[5] = _wrap(heading + base - six_sigma(c_rot, kt, cnt[1]))
            else:  # per_run: the heading error never changes
                st[5] = _wrap(heading + base)
            cnt[1] += 1
        st[2] = heading
        # straight leg: actual = commanded * (1 + e_t); the ring fires by the odometer
        lc = la / (1.0 + six_sigma(c_trans, kl, cnt[2]))
        cnt[2] += 1
        cq, sq = np.cos(st[5]), np.sin(st[5])
        k = 1
        while True:
            sc = min(k * fire_every, lc)
            n = cnt[0]
            if n >= MAX_FIRINGS:
                raise ValueError("exploration exceeded MAX_FIRINGS firings")
            true[n, 0], true[n, 1], true[n, 2] = st[0] + ax * (sc / lc), st[1] + ay * (sc / lc), st[2]
            dr[n, 0], dr[n, 1], dr[n, 2] = st[3] + cq * sc, st[4] + sq * sc, st[5]
            cnt[0] = n + 1
            if sc >= lc:
                break
            k += 1
        st[0], st[1] = path[s, 0], path[s, 1]
        st[3], st[4] = st[3] + cq * lc, st[4] + sq * lc


@numba.njit(cache=True)
def explore(free, cells, x0, y0, h, keys, waypoints, min_leg, fire_every, c_rot, c_trans, start_err, mode=0):
    """Simulate one exploration run.

    Parameters
    ----------
    free : ndarray of shape (ny, nx), bool
        The robot's free region (:class:`gslbench.datasets.simulator.cspace.FreeSpace`).
    cells : ndarray of int64
        Its flat cell indices.
    x0, y0, h : float
        Grid origin and cell size.
    keys : ndarray of uint64
        The run's stream keys (:func:`gslbench.datasets.simulator.corruption.stream_keys`).
    waypoints : int
    min_leg, fire_every : float
        Metres.
    c_rot : float
        Rotation corruption range C_r in radians.
    c_trans : float
        Translation corruption range C_t.
    start_err : float
        Start heading error range in radians (uniform in [-start_err, start_err]).
    mode : int
        How turn errors enter the heading: a :data:`ROTATION_ERROR_MODES` code (0, accumulate,
        is the default).

    Returns
    -------
    poses_true, poses_dr : ndarray of shape (n_firings, 3)
        Actual and dead-reckoned x, y, heading of every firing; row 0 is the start.
    sw_firing : int
        Row of the firing that ended the south-west leg.
    """
    true = np.empty((MAX_FIRINGS, 3))
    dr = np.empty((MAX_FIRINGS, 3))
    kp, kt, kl, ks = keys[PATH], keys[TURN], keys[LEG], keys[START]
    st = np.empty(6)
    st[0], st[1] = _random_point(free, cells, x0, y0, h, kp, 0)
    st[2] = 2.0 * np.pi * stream_uniform(ks, 0) - np.pi
    # the lost robot's frame: origin at its start, heading believed with an error (§1.1)
    base = start_err * (2.0 * stream_uniform(ks, 1) - 1.0)
    if mode != _ACCUMULATE and mode != _PER_LEG:  # per_run: one error, from the first firing on
        base -= six_sigma(c_rot, kt, 0)
    st[3], st[4], st[5] = 0.0, 0.0, _wrap(st[2] + base)
    true[0, :] = st[:3]
    dr[0, :] = st[3:]
    cnt = np.array([1, 0, 0], dtype=np.int64)
    work = astar_workspace(free)
    sw_slot = min(waypoints, int(stream_uniform(kp, 3) * (waypoints + 1)))
    sw_firing = -1
    for step in range(waypoints + 1):
        if step == sw_slot:  # the south-west leg (§4.1), re-aimed after each round's drift
            for rnd in range(SW_ROUNDS):
                tx, ty = _believed_sw(free, cells, x0, y0, h, st[5] - st[2])
                if rnd > 0 and np.hypot(tx - st[0], ty - st[1]) <= SW_TOLERANCE_M:
                    break
                _drive(free, x0, y0, h, tx, ty, st, cnt, true, dr, kt, kl, fire_every, c_rot, c_trans, work, mode, base)
            sw_firing = cnt[0] - 1
        if step < waypoints:
            # candidate k of waypoint `step` is always the same draw: paired across corruption levels
            for k in range(_WAYPOINT_TRIES):
                tx, ty = _random_point(free, cells, x0, y0, h, kp, 4 + 3 * (step * _WAYPOINT_TRIES + k))
                if np.hypot(tx - st[0], ty - st[1]) >= min_leg:
                    break
            _drive(free, x0, y0, h, tx, ty, st, cnt, true, dr, kt, kl, fire_every, c_rot, c_trans, work, mode, base)
    n = cnt[0]
    return true[:n].copy(), dr[:n].copy(), sw_firing
