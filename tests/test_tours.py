"""Tours through a building's rooms (issue 23): the data, the drive's odometry, the filter, the ``tour`` method."""

from __future__ import annotations

import io
import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy.special import logsumexp

from building_maps import corridor_building, write_building
from square_rooms import square_echoes
from gslbench.datasets.buildings.building import load_building
from gslbench.datasets.buildings.generate import generate_buildings
from gslbench.datasets.buildings.graph import room_graph
from gslbench.datasets.buildings.source import BuildingsSource
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.datasets.buildings.tours import dead_reckoned_drive
from gslbench.datasets.dataset import Dataset, Run, Tour
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.spec import Corruption
from gslbench.datasets.source import dataset_split
from gslbench.methods.scancontext import ScanContextClassifier
from gslbench.methods.tour import TourClassifier, anchor_move
from gslbench.methods.tour_filter import filter_rooms

CORRUPTION = {"train_corruption": {"sonar": 0.05, "rotation_deg": 9.0, "translation": 0.05},
              "test_corruption": {"sonar": 0.15, "rotation_deg": 18.0, "translation": 0.10}}


@pytest.fixture(scope="module")
def corridor(tmp_path_factory) -> Path:
    return write_building(tmp_path_factory.mktemp("tours") / "corridor", *corridor_building())


def _spec(folder: Path, tour_rooms: int, **changes) -> BuildingsSpec:
    table = {"buildings": str(folder.parent), "select": [folder.name], "train_per_room": 4, "test_per_room": 3,
             "tour_rooms": tour_rooms, **CORRUPTION, **changes}
    return BuildingsSpec.from_mapping(table)


@pytest.fixture(scope="module")
def datasets(corridor) -> dict[int, Dataset]:
    return {k: generate_buildings(_spec(corridor, k)) for k in (1, 3, 5)}


# ---------------------------------------------------------------------- the data
def test_test_and_training_sets_are_those_of_single_rooms(datasets):
    single = datasets[1]
    assert single.drive_from is None and single.tour_rooms == 1
    for k in (3, 5):
        data = datasets[k]
        n = single.n_sets
        assert data.tour_rooms == k
        assert np.array_equal(data.split[:n], single.split) and set(data.split[n:]) == {"tour"}
        assert np.array_equal(data.labels[:n], single.labels)
        assert np.array_equal(data.offsets[: n + 1], single.offsets) and np.array_equal(data.points[: single.offsets[-1]], single.points)
        assert np.array_equal(data.images[:n], single.images)


def test_every_drive_follows_a_route_of_the_room_graph(corridor, datasets):
    graph = room_graph(load_building(corridor))
    number = {i: int(name.split("-")[-1]) for i, name in enumerate(datasets[5].rooms)}
    routes = graph.routes()
    data = datasets[5]
    driven = 0
    for i in range(data.n_sets):
        j = int(data.drive_from[i])
        if j < 0:
            continue
        driven += 1
        assert (number[int(data.labels[j])], number[int(data.labels[i])]) in routes
        assert data.split[j] == ("train" if data.split[i] == "train" else "tour")
    assert driven > 0
    # the store room (5) has no door: its sets have no tour, and no drive leaves it
    store = [c for c, n in number.items() if n == 5][0]
    assert all(data.drive_from[i] == -1 for i in np.flatnonzero(data.labels == store))
    assert not any(data.labels[j] == store for j in data.drive_from if j >= 0)


def test_tours_have_k_rooms_and_a_shorter_tour_is_the_tail_of_a_longer(datasets):
    long, short = datasets[5], datasets[3]
    for i in long.indices("test"):
        a, b = long.run(int(i)), short.run(int(i))
        if a.tour is None:
            assert b.tour is None
            continue
        assert len(a.tour.runs) == 4 and len(b.tour.runs) == 2 and a.tour.labels is None
        for x, y in zip(a.tour.runs[-2:], b.tour.runs):
            assert np.array_equal(x.points, y.points) and np.array_equal(x.poses_dr, y.poses_dr)
        assert np.array_equal(a.tour.drives[-2:], b.tour.drives)


def test_training_tours_are_told_their_rooms_and_test_tours_never(datasets):
    data = datasets[3]
    train, test = dataset_split(data, "train"), dataset_split(data, "test")
    told = [r.tour for r in train.runs if r.tour is not None]
    assert told and all(t.labels is not None and len(t.labels) == len(t.runs) for t in told)
    assert all(r.tour is None or r.tour.labels is None for r in test.runs)
    # a told label is the room of the run it names
    i = next(int(i) for i in data.indices("train") if data.drive_from[i] >= 0)
    assert data.run(i, np.arange(len(data.rooms))).tour.labels[-1] == data.labels[data.drive_from[i]]


def test_npz_round_trip_keeps_the_tours(datasets, tmp_path):
    buffer = io.BytesIO()
    datasets[3].save_npz(buffer)
    path = tmp_path / "d.npz"
    path.write_bytes(buffer.getvalue())
    back = Dataset.load_npz(path, require_checksum=True)
    assert back.tour_rooms == 3
    assert np.array_equal(back.drive_from, datasets[3].drive_from)
    assert np.array_equal(back.drives, datasets[3].drives, equal_nan=True)


def test_the_spec_key_changes_only_with_tours(corridor):
    assert "tour_rooms" not in _spec(corridor, 1).to_dict()
    assert _spec(corridor, 1).canonical_json() != _spec(corridor, 2).canonical_json()


def test_a_list_of_tour_rooms_gives_one_dataset_each(corridor):
    table = {"source": "buildings", "buildings": str(corridor.parent), "select": [corridor.name], "tour_rooms": [1, 2, 5]}
    parts = BuildingsSource.from_table(table, corridor.parent, "[dataset]").parts()
    assert [p.spec.tour_rooms for p in parts] == [1, 2, 5]
    assert [p.row_values()["tour_rooms"] for p in parts] == [1, 2, 5]


@pytest.mark.parametrize("value", [0, 11, "3", True, 2.0, [2, 2], []])
def test_bad_tour_rooms_is_refused_in_one_line(corridor, value):
    table = {"source": "buildings", "buildings": str(corridor.parent), "select": [corridor.name], "tour_rooms": value}
    with pytest.raises(InputError) as exc:
        BuildingsSource.from_table(table, corridor.parent, "[dataset]")
    assert str(exc.value).startswith("[dataset].tour_rooms = ") and "\n" not in str(exc.value)


# ---------------------------------------------------------------------- the drive's odometry
def test_an_uncorrupted_drive_is_the_true_motion_in_the_end_pose_frame():
    end = np.array([2.0, 1.0, np.pi / 2])  # facing north
    start = np.array([3.0, 3.0, 0.0])
    drive = dead_reckoned_drive(end, [(2.0, 3.0)], start, Corruption(0.0, 0.0, 0.0), (1, 2, 3))
    # north 2 m, then east 1 m: in the end pose's frame (x ahead = north, y left = west) that is (2, -1)
    assert np.allclose(drive, [2.0, -1.0, -np.pi / 2, 3.0])


def test_turn_errors_by_reading_of_the_rotation_corruption():
    """A drive with two turns: ``per_run`` has no turn error (the believed change is the true one);
    ``accumulate`` keeps every turn's error; ``per_leg``'s first turn replaces the run's last turn error."""
    end, start = np.array([0.0, 0.0, 0.0]), np.array([2.0, 2.0, np.pi])
    c, key = Corruption(0.0, 18.0, 0.0), (3, 4)
    true = dead_reckoned_drive(end, [(2.0, 0.0)], start, Corruption(0.0, 0.0, 0.0), key)
    assert np.allclose(dead_reckoned_drive(end, [(2.0, 0.0)], start, c, key, "per_run", 0.3), true)
    acc = dead_reckoned_drive(end, [(2.0, 0.0)], start, c, key, "accumulate")
    error = (acc[2] - true[2] + np.pi) % (2 * np.pi) - np.pi
    assert acc[3] == pytest.approx(true[3]) and 0 < abs(error) <= 2 * np.radians(18)
    leg0 = dead_reckoned_drive(end, [(2.0, 0.0)], start, c, key, "per_leg", 0.0)
    leg1 = dead_reckoned_drive(end, [(2.0, 0.0)], start, c, key, "per_leg", 0.1)
    assert leg1[2] == pytest.approx(leg0[2] - 0.1)  # the run's last turn error (+0.1 believed) is replaced


def test_a_corrupted_drive_errs_within_the_six_sigma_bounds_and_is_seeded():
    end, start = np.array([0.0, 0.0, 0.0]), np.array([10.0, 0.0, 0.0])
    c = Corruption(0.0, 18.0, 0.10)
    a = dead_reckoned_drive(end, [(5.0, 0.0)], start, c, (7, 0))
    assert np.array_equal(a, dead_reckoned_drive(end, [(5.0, 0.0)], start, c, (7, 0)))
    assert not np.array_equal(a, dead_reckoned_drive(end, [(5.0, 0.0)], start, c, (7, 1)))
    # a straight drive has no turn: only the two legs' length errors, each within 10 %
    assert a[1] == 0.0 and a[2] == 0.0 and 10 / 1.1 <= a[3] <= 10 / 0.9 and a[0] == pytest.approx(a[3])


# ---------------------------------------------------------------------- the filter, against every room sequence
def _enumerated(log_e: np.ndarray, log_m: list[np.ndarray], log_prior: np.ndarray) -> np.ndarray:
    k, n = log_e.shape
    joint = np.full(n, -np.inf)
    for seq in itertools.product(range(n), repeat=k):
        value = log_prior[seq[-1]] + sum(log_e[i, r] for i, r in enumerate(seq))
        value += sum(log_m[i - 1][seq[i - 1], seq[i]] for i in range(1, k))
        joint[seq[-1]] = np.logaddexp(joint[seq[-1]], value)
    return joint - logsumexp(joint)


def test_filter_equals_the_sum_over_every_room_sequence():
    rng = np.random.default_rng(0)
    n, k = 4, 5
    log_e = np.log(rng.dirichlet(np.ones(n), size=k))
    log_m = [np.log(rng.random((n, n))) for _ in range(k - 1)]
    log_prior = np.log(rng.dirichlet(np.ones(n)))
    got = filter_rooms(log_e, log_m, log_prior)
    for cut in range(1, k + 1):  # every row: the tour cut after that room
        assert np.allclose(got[cut - 1], _enumerated(log_e[:cut], log_m[: cut - 1], log_prior))


def test_filter_refuses_a_wrong_number_of_drives():
    with pytest.raises(ValueError, match="2 drives for a tour of 2 rooms"):
        filter_rooms(np.zeros((2, 3)), [np.zeros((3, 3))] * 2)


# ---------------------------------------------------------------------- the tour method
def _run(points: np.ndarray) -> Run:
    poses = np.zeros((1, 3))
    return Run(points, poses, np.zeros(len(points), dtype=np.int64))


def test_tour_tells_two_identical_rooms_apart_by_the_room_before(tmp_path):
    """Oracle: rooms 0 and 1 are the same square (a single-room method can only guess); room 0 is
    always entered from room 2 (a small square) 5 m east, room 1 from room 3 (a large one) 5 m north.
    After two rooms the answer is known, and the tour gets every set right."""
    rng = np.random.default_rng(1)
    sizes = {0: 4.0, 1: 4.0, 2: 2.0, 3: 7.0}
    before = {0: (2, np.array([5.0, 0.0, 0.0, 5.0])), 1: (3, np.array([0.0, 5.0, 0.0, 5.0]))}

    def toured(room: int, told: bool) -> Run:
        own = _run(square_echoes(sizes[room], rng))
        if room not in before:
            return own
        prev, drive = before[room]
        return Run(own.points, own.poses_dr, own.point_pose,
                   Tour((_run(square_echoes(sizes[prev], rng)),), drive[None, :], np.array([prev]) if told else None))

    y = np.repeat([0, 1, 2, 3], 8)
    train = [toured(int(r), True) for r in y]
    y_test = np.repeat([0, 1], 10)
    test = [toured(int(r), False) for r in y_test]
    base = ScanContextClassifier()
    base.fit(base.prepare(train), y)
    alone = np.mean(base.predict(base.prepare(test)) == y_test)
    tour = TourClassifier(base="scancontext")
    tour.fit(tour.prepare(train), y)
    assert alone < 0.8  # the squares look the same
    assert np.mean(tour.predict(tour.prepare(test)) == y_test) == 1.0


def test_without_a_tour_the_tour_method_predicts_as_its_base(datasets):
    data = datasets[1]
    train, test = dataset_split(data, "train"), dataset_split(data, "test")
    base = ScanContextClassifier()
    base.fit(base.prepare(train.runs), train.labels)
    tour = TourClassifier(base="scancontext")
    tour.fit(tour.prepare(train.runs), train.labels)
    assert np.array_equal(tour.predict(tour.prepare(test.runs)), base.predict(base.prepare(test.runs)))


def test_non_finite_scores_keep_their_order_and_a_row_without_any_is_uniform():
    from gslbench.methods.tour import _finite_scores

    got = _finite_scores(np.array([[1.0, -np.inf, 3.0], [np.inf, 0.0, 2.0], [np.nan, -np.inf, np.inf * 0]]))
    assert got[0, 1] < got[0, 0] < got[0, 2] and got[1, 0] > got[1, 2] > got[1, 1]
    assert np.array_equal(got[2], np.zeros(3)) and np.isfinite(got).all()


@pytest.mark.parametrize("drive", ["anchors", "displacement", "path_length", "none"])
def test_every_drive_feature_filters_a_tour_of_three(datasets, drive):
    data = datasets[3]
    train, test = dataset_split(data, "train"), dataset_split(data, "test")
    tour = TourClassifier(base="scancontext", drive=drive)
    X = tour.prepare(test.runs)
    assert [len(m) for m in X.moves] == [len(d) for d in X.drives]  # one row per drive, whatever the feature
    tour.fit(tour.prepare(train.runs), train.labels)
    posterior = tour.decision_function(X)
    assert posterior.shape == (len(test.runs), len(data.rooms)) and np.allclose(np.exp(posterior).sum(axis=1), 1.0)
    assert set(tour.predict(X)) <= set(train.labels)


def test_anchor_move_is_the_vector_between_the_two_rooms_anchors():
    """Two runs of rooms 3 m apart, mapped without drift: whatever the poses, the vector is 3 m east."""
    rng = np.random.default_rng(2)
    room = square_echoes(2.0, rng)
    before = Run(room - [0.5, 0.5], np.array([[0.0, 0.0, 0.0], [1.0, 1.0, np.pi / 2]]), np.zeros(len(room), dtype=np.int64))
    after = Run(room + [3.0, 0.0] - [4.0, 1.0], np.array([[0.0, 0.0, 0.0]]), np.zeros(len(room), dtype=np.int64))
    # from (0.5, 0.5) + (1, 1) in the world to the next start (4, 1): ahead (north) 0, left (west) -2.5
    drive = np.array([-0.5, -2.5, -np.pi / 2, 3.0])
    assert np.allclose(anchor_move(before, after, drive, 0.0), [3.0, 0.0], atol=1e-9)


def test_drift_correction_takes_the_heading_drift_out_of_the_drive():
    """The run before ended believing it faced 20° left of where it did: its drive, measured in that
    believed frame, points 20° off. The next run starts north-up; with the correction the vector is
    the true 3 m east, without it the drive is turned by the wrong end heading."""
    rng = np.random.default_rng(3)
    room = square_echoes(2.0, rng)
    drift = np.radians(20.0)
    before = Run(room, np.array([[0.0, 0.0, 0.0], [1.0, 1.0, drift]]), np.zeros(len(room), dtype=np.int64))  # truly facing east
    after = Run(room + [3.0, 0.0] - [4.0, 1.0], np.array([[0.0, 0.0, 0.0]]), np.zeros(len(room), dtype=np.int64))
    # truly 3 m straight on (east) from (1, 1) to the start (4, 1), no turn: the odometry says 3 m ahead; the robot ends
    # the drive believing it faces 20°, and starts the next run believing 0 (north-up): the 20° are the drift
    drive = np.array([3.0, 0.0, 0.0, 3.0])
    assert np.allclose(anchor_move(before, after, drive, 0.0, drift_correction=True), [3.0, 0.0], atol=1e-9)
    off = anchor_move(before, after, drive, 0.0, drift_correction=False)
    assert np.allclose(off, [3.0 * np.cos(drift), 3.0 * np.sin(drift)], atol=1e-9)


def test_a_pooled_part_cannot_have_tours(corridor):
    from gslbench.datasets.pooled import PooledSource

    table = {"source": "pooled", "part": [{"source": "buildings", "buildings": str(corridor.parent), "select": [corridor.name],
                                            "tour_rooms": 2}]}
    with pytest.raises(InputError, match=r"tour_rooms: a pooled part cannot have tours"):
        PooledSource.from_table(table, corridor.parent, "[dataset]")


def _tour_config(tmp_path: Path, corridor: Path, base: str) -> Path:
    """A config of the corridor building at tour lengths 1 and 3: ``base`` alone and ``tour`` on it."""
    config = tmp_path / "tours.toml"
    config.write_text(f"""title = "tours"
[dataset]
source = "buildings"
buildings = "{corridor.parent}"
select = ["{corridor.name}"]
tour_rooms = [1, 3]
train_per_room = 4
test_per_room = 3
seeds = [0]

[[method]]
name = "{base}"

[[method]]
name = "tour"
params = {{base = "{base}"}}

[execution]
jobs = 1
""")
    return config


def test_a_seeded_base_trains_with_one_seed_at_every_tour_length_and_inside_tour(corridor, tmp_path):
    from gslbench.benchmark.harness.config import load_config
    from gslbench.benchmark.harness.matrix import expand
    from gslbench.methods.base import load_method

    config = _tour_config(tmp_path, corridor, "mlp")
    seeds = {(c.method, c.source.spec.tour_rooms): c.estimator_params(load_method(c.method))["random_state"]
             for c in expand(load_config(config))}
    assert len(seeds) == 4 and len(set(seeds.values())) == 1, seeds


@pytest.mark.parametrize("params, message", [
    ({"base": "tour"}, "base = 'tour'"),
    ({"base": "no-such-method"}, "base = 'no-such-method'"),
    ({"base": "mcl"}, "base = 'mcl': knows floor_plan"),
    ({"base": "scancontext", "base_params": {"rings": 0}}, "base_params: rings = 0"),
    ({"base_params": {"rings": 20}}, "base_params: 'rings' is not a parameter of driftmatch"),
])
def test_bad_base_is_refused_in_one_line(params, message):
    with pytest.raises(InputError) as exc:
        TourClassifier(**params).check_params()
    assert str(exc.value).startswith(message) and "\n" not in str(exc.value)


# ---------------------------------------------------------------------- through the harness
@pytest.mark.slow
def test_a_tour_study_runs_end_to_end_and_reports_equal_terms(corridor, tmp_path):
    import pandas as pd

    from gslbench.benchmark.cli.main import main

    config = _tour_config(tmp_path, corridor, "scancontext")
    assert main(["run", str(config), "--out", str(tmp_path / "out")]) == 0
    rows = pd.read_csv(tmp_path / "out" / "results.csv")
    assert sorted(rows["tour_rooms"].unique()) == [1, 3] and (rows["status"] == "ok").all()
    base = rows[rows["method"] == "scancontext"].set_index("tour_rooms")
    assert base.loc[1, "y_pred"] == base.loc[3, "y_pred"] and base.loc[1, "y_true"] == base.loc[3, "y_true"]
    tour = rows[rows["method"] == "tour"].set_index("tour_rooms")
    assert tour.loc[1, "y_pred"] == base.loc[1, "y_pred"]  # no tour: the base's own predictions
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Tours: the room after a walk through several" in report
    assert "comparisons): identical in every one." in report


def test_the_hardest_building_is_decided_without_the_floor_plan():
    import pandas as pd

    from gslbench.benchmark.report.tours import _hardest, _hardest_candidates

    rows = pd.DataFrame({"building": ["a", "a", "b", "b"], "variant": ["tour", "tour_plan", "tour", "tour_plan"],
                         "tour_rooms": [5] * 4, "accuracy": [0.70, 0.90, 0.80, 0.80]})
    variants = ["driftmatch", "tour", "tour_plan"]
    chosen = _hardest_candidates(variants, ["tour", "tour_plan"], {"tour_plan"})
    assert chosen == ["tour"] and _hardest(rows, ["a", "b"], chosen, [5]) == ("a", "tour")
    assert _hardest(rows, ["a", "b"], ["tour", "tour_plan"], [5]) == ("b", "tour")  # with the plan's 90 %, a looks easier
    assert _hardest_candidates(variants, ["tour_plan"], {"tour_plan"}) == ["tour_plan"]
    assert _hardest_candidates(variants, [], set()) == variants
