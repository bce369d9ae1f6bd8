"""Tours: the lost robot walks on through the building's doors (issue 23).

With ``[dataset] tour_rooms = k`` (k > 1) a buildings dataset holds, besides today's sets:

* **Test tours.** Each test set is the *last* room of a tour of up to k rooms. The rooms before
  it are drawn backwards along the room graph (:mod:`.graph`): from the set's room, the room
  before is drawn uniformly among the class rooms with a drive into it
  (:meth:`~.graph.RoomGraph.routes`), and so on. Each earlier room gets a run of its own
  (split ``"tour"``, simulated as a test set: test corruption, test doors, test furniture),
  from streams keyed by ``(seed, TOUR_SPLIT_ID, class, set, step)``; the walk from
  ``(seed, TOUR_SPLIT_ID, class, set, WALK)``. So the test sets themselves are exactly those
  of ``tour_rooms = 1`` (a method that ignores the tour predicts the same), and a shorter tour
  is the tail of a longer one (k = 3's earlier rooms are the last two of k = 5's). A room that
  no drive enters ends its tour early: the tour then has fewer than k rooms.
* **Training drives.** Training set ``j`` of room ``b`` was driven to from training set ``j``
  of a room drawn the same way (``(seed, train, class, set, WALK)``): following these links gives
  training tours of up to k rooms, from training seeds' streams only and no extra simulation.
* **Drives.** Between two runs the robot drives from the last actual pose of the run before,
  straight through the centre of each door of the route, to the first actual pose of the next
  run (a polyline; not planned around furniture: the odometry is what matters), and turns to
  that pose's heading. Odometry corrupts it as the run's own motion (§2.2.2, the split's C_r and
  C_t, :data:`~gslbench.datasets.simulator.robot.ROTATION_ERROR_MODES`): each turn's error, each
  leg's length error, from streams keyed by ``(seed, split id, class, set, DRIVE)``. The method
  gets only the dead-reckoned result (:class:`~gslbench.datasets.dataset.Tour`): the next run's
  start in the frame of the last dead-reckoned pose of the run before, and the odometer's path
  length; never the true drive.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from gslbench.datasets.buildings.building import Building
from gslbench.datasets.buildings.generate import RoomModels, classes, simulate_building_sets
from gslbench.datasets.buildings.graph import room_graph
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.datasets.dataset import Dataset
from gslbench.datasets.simulator.corruption import N_STREAMS, six_sigma
from gslbench.datasets.simulator.generate import SPLIT_IDS, dataset_from_runs, run_corruption, simulate_run
from gslbench.datasets.simulator.robot import ROTATION_ERROR_MODES
from gslbench.datasets.simulator.spec import Corruption

#: the split of a tour's earlier rooms, and the id that keys their streams
TOUR_SPLIT = "tour"
TOUR_SPLIT_ID = 2
#: last words of the seeds of a tour's walk and of a drive (streams of their own)
WALK = 0x77616C6B  # "walk"
DRIVE = 0x64726976  # "driv"


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


def dead_reckoned_drive(end: np.ndarray, waypoints: Sequence[tuple[float, float]], start: np.ndarray,
                        corruption: Corruption, key: tuple[int, ...], rotation_error: str = "accumulate",
                        turn_error_at_end: float = 0.0) -> np.ndarray:
    """The odometry of one drive between two runs (module docstring).

    Parameters
    ----------
    end : ndarray of shape (3,)
        The last actual pose (x, y, heading) of the run before.
    waypoints : sequence of (x, y)
        The door centres of the route, in order.
    start : ndarray of shape (3,)
        The first actual pose of the next run.
    corruption : Corruption
        C_r and C_t of the drive (its split's).
    key : tuple of int
        The drive's seed words: its turn and leg streams are drawn from ``SeedSequence(key)``.
    rotation_error : str
        A :data:`~gslbench.datasets.simulator.robot.ROTATION_ERROR_MODES` reading of §2.2.2.
    turn_error_at_end : float
        The part of the run before's heading error (believed minus actual, rad) that its turns
        made, at its end: under ``"per_leg"`` the drive's first turn replaces it.

    Returns
    -------
    ndarray of shape (4,)
        x, y, heading change of the next run's start in the frame of the believed end pose, and
        the odometer's path length (metres).
    """
    if rotation_error not in ROTATION_ERROR_MODES:
        raise ValueError(f"rotation_error = {rotation_error!r}: must be one of {', '.join(ROTATION_ERROR_MODES)}")
    turn_key, leg_key = np.random.SeedSequence(list(key)).generate_state(2, dtype=np.uint64)
    c_rot, c_trans = np.radians(corruption.rotation_deg), corruption.translation
    heading, believed = float(end[2]), 0.0  # actual heading (world); believed heading (the end pose's frame)
    x = y = path = 0.0
    turns = legs = 0
    here = np.asarray(end[:2], dtype=np.float64)

    def turn_to(target: float) -> None:
        nonlocal heading, believed, turns
        turn = _wrap(target - heading)
        if turn != 0.0:
            error = six_sigma(c_rot, turn_key, np.int64(turns))
            if rotation_error == "accumulate":
                believed = _wrap(believed + turn - error)
            elif rotation_error == "per_leg":  # this turn's error replaces the last one's
                believed = _wrap(target - float(end[2]) - error - turn_error_at_end)
            else:  # per_run: the heading error never changes
                believed = _wrap(target - float(end[2]))
            turns += 1
        heading = target

    for point in [*waypoints, tuple(start[:2])]:
        leg = np.asarray(point, dtype=np.float64) - here
        length = float(np.hypot(*leg))
        if length < 1e-9:
            continue
        turn_to(float(np.arctan2(leg[1], leg[0])))
        commanded = length / (1.0 + six_sigma(c_trans, leg_key, np.int64(legs)))
        legs += 1
        x, y, path = x + commanded * np.cos(believed), y + commanded * np.sin(believed), path + commanded
        here = np.asarray(point, dtype=np.float64)
    turn_to(float(start[2]))
    return np.array([x, y, believed, path])


class TourPlan:
    """Which class rooms a drive enters each room from, and through which doors (module docstring).

    Parameters
    ----------
    buildings : list of Building
        The dataset's buildings, loaded (class order: :func:`~.generate.classes`).

    Attributes
    ----------
    before : list of list of int
        For each class, the classes a drive can come from (ascending).
    """

    def __init__(self, buildings: list[Building]):
        rooms = classes(buildings)
        index = {(b.name, r.number): c for c, (b, r) in enumerate(rooms)}
        self.before: list[list[int]] = [[] for _ in rooms]
        self._doors: dict[tuple[int, int], list[tuple[float, float]]] = {}
        for building in buildings:
            for (a, b), doors in room_graph(building).routes().items():
                ca, cb = index[(building.name, a)], index[(building.name, b)]
                self.before[cb].append(ca)
                self._doors[(ca, cb)] = [d.centre for d in doors]
        for lst in self.before:
            lst.sort()

    def doors(self, a: int, b: int) -> list[tuple[float, float]]:
        """The door centres of the drive from class ``a`` into class ``b``."""
        return self._doors[(a, b)]

    def walk_back(self, c: int, steps: int, key: tuple[int, ...]) -> list[int]:
        """Up to ``steps`` classes before class ``c``, newest first, drawn from ``SeedSequence(key)``
        (fewer when a room has no drive into it); the draw of step s never depends on ``steps``."""
        rng = np.random.default_rng(np.random.SeedSequence(list(key)))
        out, here = [], c
        for _ in range(steps):
            if not self.before[here]:
                break
            here = self.before[here][int(rng.integers(len(self.before[here])))]
            out.append(here)
        return out


def tour_dataset(spec: BuildingsSpec, splits: Sequence[str], buildings: list[Building], names: Sequence[str]) -> Dataset:
    """The dataset of a spec with ``tour_rooms > 1`` (module docstring): today's sets, then the
    earlier rooms of the test tours (split ``"tour"``), with ``drive_from`` and ``drives``.

    Parameters
    ----------
    spec : BuildingsSpec
    splits : sequence of {"train", "test"}
    buildings : list of Building
        ``spec.load()``.
    names : sequence of str
        The class names.
    """
    sim = spec.simulation
    plan = TourPlan(buildings)
    models = RoomModels(spec, buildings)
    runs = list(simulate_building_sets(spec, splits, buildings))
    per_room = {"train": sim.train_per_room, "test": sim.test_per_room}
    index: dict[tuple[str, int, int], int] = {}
    seen: dict[tuple[str, int], int] = {}
    for i, (split, c, _) in enumerate(runs):
        j = seen.get((split, c), 0)
        seen[(split, c)] = j + 1
        index[(split, c, j)] = i
    drive_from: list[int] = [-1] * len(runs)
    drives: list[np.ndarray] = [np.full(4, np.nan)] * len(runs)

    def drive(before: int, after: int, a: int, b: int, key: tuple[int, ...], corruption: Corruption) -> None:
        drive_from[after] = before
        run = runs[before][2]
        heading_error = run.poses_dr[:, 2] - run.poses_true[:, 2]
        turned = _wrap(float(heading_error[-1] - heading_error[0]))  # the start error excluded
        drives[after] = dead_reckoned_drive(run.poses_true[-1], plan.doors(a, b), runs[after][2].poses_true[0],
                                            corruption, key, sim.rotation_error, turned)

    if "train" in splits:
        for c in range(len(names)):
            for j in range(per_room["train"]):
                before = plan.walk_back(c, 1, (sim.seed, SPLIT_IDS["train"], c, j, WALK))
                if before:
                    key = (sim.seed, SPLIT_IDS["train"], c, j, DRIVE)
                    drive(index[("train", before[0], j)], index[("train", c, j)], before[0], c, key, run_corruption(sim, "train", c, j))
    if "test" in splits:
        for c in range(len(names)):
            for j in range(per_room["test"]):
                after, room = index[("test", c, j)], c
                for step, a in enumerate(plan.walk_back(c, spec.tour_rooms - 1, (sim.seed, TOUR_SPLIT_ID, c, j, WALK)), 1):
                    keys = np.random.SeedSequence([sim.seed, TOUR_SPLIT_ID, c, j, step]).generate_state(N_STREAMS, dtype=np.uint64)
                    runs.append((TOUR_SPLIT, a, simulate_run(models.model(a, TOUR_SPLIT), keys, sim.test_corruption, sim)))
                    drive_from.append(-1)
                    drives.append(np.full(4, np.nan))
                    drive(len(runs) - 1, after, a, room, (sim.seed, TOUR_SPLIT_ID, c, j, step, DRIVE), sim.test_corruption)
                    after, room = len(runs) - 1, a
    data = dataset_from_runs(runs, names, spec.canonical_json())
    return dataclasses.replace(data, drive_from=np.array(drive_from, dtype=np.int64), drives=np.vstack(drives),
                               tour_rooms=spec.tour_rooms)
