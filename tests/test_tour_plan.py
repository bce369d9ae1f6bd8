"""``tour_plan`` (issue 23): the tour filter handed the floor plan's room graph and geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from building_maps import corridor_building, write_building
from square_rooms import square_echoes
from gslbench.datasets.buildings.building import load_building
from gslbench.datasets.buildings.floor_plan import buildings_floor_plan
from gslbench.datasets.buildings.graph import room_graph
from gslbench.datasets.dataset import Run, Tour
from gslbench.datasets.errors import InputError
from gslbench.datasets.floor_plan import OccupancyMap
from gslbench.methods.base import load_method
from gslbench.methods.checks import check_method
from gslbench.methods.scancontext import ScanContextClassifier
from gslbench.methods.tour import TourClassifier
from gslbench.methods.tour_plan import TourPlanClassifier, plan_anchors

RES = 0.05
#: the hand-made rooms: south-west corner (x, y) and side, metres; 0 and 1 are the same square
ROOMS = {0: (5.0, 0.0, 4.0), 1: (0.0, 5.0, 4.0), 2: (0.0, 0.0, 2.0), 3: (12.0, 0.0, 7.0)}


def _plan(routes: set[tuple[int, int]] | None) -> OccupancyMap:
    """The four square rooms on a grid, each inside a one-cell wall."""
    room = np.full((int(12 / RES), int(22 / RES)), -1, dtype=np.int64)
    for r, (x, y, side) in ROOMS.items():
        room[int(round((y + 1) / RES)) : int(round((y + 1 + side) / RES)), int(round((x + 1) / RES)) : int(round((x + 1 + side) / RES))] = r
    free = room >= 0
    near = ndimage.binary_dilation(free, structure=np.ones((3, 3), dtype=bool))
    return OccupancyMap(free=free, surface=near & ~free, room=room, rooms=tuple(f"room-{r}" for r in sorted(ROOMS)),
                        resolution=RES, origin=(-1.0, -1.0), routes=None if routes is None else frozenset(routes))


def _run(room: int, rng: np.random.Generator, before: int | None = None) -> Run:
    """A run of ``room`` (north-up, starting and ending at its south-west corner); with ``before``, the
    test tour from that room, its drive the true vector between the two corners (no drift)."""
    points = square_echoes(ROOMS[room][2], rng)
    run = Run(points, np.zeros((1, 3)), np.zeros(len(points), dtype=np.int64))
    if before is None:
        return run
    move = np.subtract(ROOMS[room][:2], ROOMS[before][:2])
    drive = np.array([move[0], move[1], 0.0, float(np.hypot(*move))])
    return Run(points, run.poses_dr, run.point_pose, Tour((_run(before, rng),), drive[None, :], None))


def _fit(cls: type, y: np.ndarray, train: list[Run], plan: OccupancyMap, **params) -> TourClassifier:
    est = cls(base="scancontext", **params)
    kwargs = {"floor_plan": plan} if cls is TourPlanClassifier else {}
    return est.fit(est.prepare(train), y, **kwargs)


def _accuracy(est: TourClassifier, test: list[Run], y: np.ndarray) -> float:
    return float(np.mean(est.predict(est.prepare(test)) == y))


@pytest.fixture()
def sets() -> tuple[np.ndarray, list[Run], np.ndarray, np.random.Generator]:
    """Training sets without any tour: nothing to learn the graph or the drives from."""
    rng = np.random.default_rng(4)
    y = np.repeat([0, 1, 2, 3], 8)
    return y, [_run(int(r), rng) for r in y], np.repeat([0, 1], 10), rng


def test_the_plans_graph_alone_tells_two_identical_rooms_apart(sets):
    """Oracle: room 0 is entered only from room 2, room 1 only from room 3 (the plan's routes); the
    runs and drives say nothing else (drive = "none"), and no training tour shows it. The plan
    variant gets every set right; ``tour``, which must learn the graph, cannot."""
    y, train, y_test, rng = sets
    test = [_run(int(r), rng, before=2 if r == 0 else 3) for r in y_test]
    plan = _plan({(2, 0), (3, 1), (0, 2), (1, 3)})
    base = ScanContextClassifier().fit(ScanContextClassifier().prepare(train), y)
    assert np.mean(base.predict(base.prepare(test)) == y_test) < 0.8  # the squares look the same
    assert _accuracy(_fit(TourClassifier, y, train, plan, drive="none"), test, y_test) < 0.8
    assert _accuracy(_fit(TourPlanClassifier, y, train, plan, drive="none"), test, y_test) == 1.0


def test_the_plans_geometry_alone_tells_two_identical_rooms_apart(sets):
    """Oracle: both test rooms are entered from room 2 and every room has a route into every other (the
    graph says nothing), but room 0 lies 5 m east of room 2 and room 1 5 m north: the plan's anchors
    tell them apart from the drive alone; the learned anchors (no training tour) cannot."""
    y, train, y_test, rng = sets
    test = [_run(int(r), rng, before=2) for r in y_test]
    plan = _plan({(a, b) for a in ROOMS for b in ROOMS if a != b})
    assert _accuracy(_fit(TourPlanClassifier, y, train, plan, geometry="learned"), test, y_test) < 0.8
    est = _fit(TourPlanClassifier, y, train, plan)
    assert _accuracy(est, test, y_test) == 1.0
    assert np.allclose(est.expected_move_[2, 0], [5.0, 0.0], atol=0.1) and np.allclose(est.expected_move_[2, 1], [0.0, 5.0], atol=0.1)


def test_plan_anchors_are_the_rooms_south_west_walls():
    anchors = plan_anchors(_plan(None), np.array([0, 1, 2, 3]), 0.0)
    corners = np.array([ROOMS[r][:2] for r in range(4)])
    assert np.allclose(anchors, corners - RES / 2, atol=1e-9)  # the wall cell's centre just outside the floor


def test_the_transitions_follow_the_routes_and_doubt_the_rest():
    y = np.repeat([0, 1, 2, 3], 2)
    rng = np.random.default_rng(5)
    est = _fit(TourPlanClassifier, y, [_run(int(r), rng) for r in y], _plan({(2, 0), (3, 0), (1, 2)}))
    before = np.exp(est.log_before_)
    assert np.allclose(before.sum(axis=0), 1.0)
    assert np.isclose(before[2, 0], before[3, 0]) and before[2, 0] > 0.49 and before[1, 0] < 1e-5
    assert before[1, 2] > 0.99
    assert np.allclose(before[:, 3], 0.25) and np.allclose(before[:, 1], 0.25)  # no route in: the plan has no say


def test_a_building_plan_carries_its_room_graph_in_class_indices(tmp_path):
    folder = write_building(tmp_path / "corridor", *corridor_building())
    building = load_building(folder)
    plan = buildings_floor_plan([building], "closed")
    number = {room.number: c for c, room in enumerate(building.rooms)}
    expected = {(number[a], number[b]) for a, b in room_graph(building).routes()}
    assert expected and plan.routes == frozenset(expected)


def test_fit_without_the_plan_is_refused_in_one_line(sets):
    y, train, _, _ = sets
    est = TourPlanClassifier(base="scancontext")
    with pytest.raises(InputError, match="knows the floor plan") as info:
        est.fit(est.prepare(train), y)
    assert "\n" not in str(info.value)


def test_it_is_registered_in_the_floor_plan_regime_and_passes_the_method_checks():
    cls = load_method("tour_plan")
    assert cls is TourPlanClassifier and cls.knows == frozenset({"floor_plan"})
    failed = [c for c in check_method(cls) if not c.passed]
    assert not failed, failed


@pytest.mark.parametrize("base", ["tour", "tour_plan", "mcl"])
def test_a_base_that_knows_the_plan_or_is_a_tour_is_refused(base):
    with pytest.raises(InputError, match="base"):
        TourPlanClassifier(base=base).check_params()


def test_bad_geometry_is_refused():
    with pytest.raises(InputError, match="geometry"):
        TourPlanClassifier(geometry="true").check_params()

