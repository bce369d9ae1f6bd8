"""The frontier method (``gslbench.methods.drift.frontier``): full-turn heading search, calibrated score."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone

from gslbench.datasets.dataset import Dataset, Run
from gslbench.datasets.errors import InputError
from gslbench.methods.base import load_method
from gslbench.methods.drift import DriftMatchClassifier, FrontierMatchClassifier
from gslbench.methods.drift.frontier import wall_weights


def _moved(run: Run, angle: float, offset: np.ndarray) -> Run:
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    poses = run.poses_dr.copy()
    poses[:, :2] = poses[:, :2] @ rot.T + offset
    poses[:, 2] += angle
    return Run(points=run.points @ rot.T + offset, poses_dr=poses, point_pose=run.point_pose)


def _train(data: Dataset, step: int = 1) -> tuple[list[Run], np.ndarray]:
    idx = data.indices("train")[::step]
    return [data.run(int(i)) for i in idx], data.labels[idx]


@pytest.fixture(scope="module")
def fitted(small_dataset: Dataset) -> FrontierMatchClassifier:
    runs, labels = _train(small_dataset)
    m = FrontierMatchClassifier(calibration="zscore")
    return m.fit(m.prepare(runs), labels)


@pytest.mark.slow
@pytest.mark.parametrize("angle_deg", [137.0, -98.0])
def test_the_full_turn_search_recovers_a_known_start_heading(fitted, small_dataset, angle_deg):
    """A training run turned by an angle off the 15-degree grid is placed where the unturned run is."""
    for k in (0, 13, 27):
        run = small_dataset.run(int(small_dataset.indices("train")[k]))
        room = int(np.flatnonzero(fitted.classes_ == small_dataset.labels[small_dataset.indices("train")[k]])[0])
        turned = _moved(run, np.radians(angle_deg), np.array([2.0, -1.0]))
        (plain,) = fitted.prepare([run])
        (moved,) = fitted.prepare([turned])
        placed = fitted._align(plain, fitted.maps_)[room][1]
        placed_turned = fitted._align(moved, fitted.maps_)[room][1]
        assert np.median(np.hypot(*(placed - placed_turned).T)) < 0.25


@pytest.mark.slow
def test_rotated_test_runs_keep_their_room(fitted, small_dataset):
    """Any start heading: driftmatch's +-45 degrees loses these runs, the full turn keeps them."""
    runs = small_dataset.runs("test")
    moved = [_moved(r, np.radians(160.0), np.array([1.5, -0.5])) for r in runs]
    same = fitted.predict(fitted.prepare(moved)) == fitted.predict(fitted.prepare(runs))
    assert np.mean(same) >= 0.9


@pytest.mark.slow
def test_calibration_is_held_out_and_is_what_the_scores_use(fitted, small_dataset):
    """Each room's statistics come from its runs scored in maps built without them: below the
    in-sample scores of the same runs in the full map; the top score is the best room's, calibrated,
    and the rooms keep driftmatch's order."""
    runs, labels = _train(small_dataset)
    legs = fitted.prepare(runs)
    raw = DriftMatchClassifier(**{k: v for k, v in fitted.get_params().items() if k not in ("calibration", "interior_weight")})
    raw.fit(legs, labels)
    in_sample = raw.decision_function(legs)
    for r, label in enumerate(fitted.classes_):
        own = in_sample[labels == label, r]
        assert fitted.calibration_[r, 0] < own.mean()
        assert 0 < fitted.calibration_[r, 1] < np.inf
    test = fitted.prepare(small_dataset.runs("test")[:8])
    plain = raw.decision_function(test)
    best = np.argmax(plain, axis=1)
    calibrated = (plain.max(axis=1) - fitted.calibration_[best, 0]) / fitted.calibration_[best, 1]
    scores = fitted.decision_function(test)
    assert np.allclose(scores.max(axis=1), calibrated)
    assert np.allclose(scores - scores.max(axis=1, keepdims=True), plain - plain.max(axis=1, keepdims=True))
    assert np.array_equal(fitted.predict(test), raw.predict(test))


@pytest.mark.slow
def test_calibration_uses_only_the_training_runs(small_dataset):
    """Same training runs, same statistics, whatever else exists; a different training set changes them."""
    runs, labels = _train(small_dataset, step=2)
    a = FrontierMatchClassifier(calibration="zscore", leg_correction=False)
    a.fit(a.prepare(runs), labels)
    b = FrontierMatchClassifier(calibration="zscore", leg_correction=False)
    b.fit(b.prepare(runs), labels)
    assert np.array_equal(a.calibration_, b.calibration_)
    other, other_labels = _train(small_dataset)
    c = FrontierMatchClassifier(calibration="zscore", leg_correction=False)
    c.fit(c.prepare(other), other_labels)
    assert not np.allclose(a.calibration_, c.calibration_)


def test_scikit_learn_conventions_and_registry():
    m = FrontierMatchClassifier()
    assert m.get_params()["calibration"] == "none" and m.get_params()["interior_weight"] == 1.0
    assert clone(m).get_params() == m.get_params()
    assert load_method("frontier") is FrontierMatchClassifier
    assert m.synapses() is None
    assert m.get_params().keys() - {"calibration", "interior_weight"} == DriftMatchClassifier().get_params().keys()


@pytest.mark.parametrize("params", [{"calibration": "zz"}, {"rotation_step_deg": 0}])
def test_bad_params_are_refused_with_their_name(params):
    name = next(iter(params))
    with pytest.raises(InputError, match=name):
        FrontierMatchClassifier(**params).check_params()


def test_wall_weights_keep_the_walls_and_weigh_down_the_furniture():
    """A square room of walls with a box inside: the box's echoes get the interior weight."""
    t = np.linspace(-4, 4, 161)
    walls = np.vstack([np.column_stack([t, np.full_like(t, -4)]), np.column_stack([t, np.full_like(t, 4)]),
                       np.column_stack([np.full_like(t, -4), t]), np.column_stack([np.full_like(t, 4), t])])
    u = np.linspace(1.0, 2.0, 21)
    box = np.vstack([np.column_stack([u, np.full_like(u, 1.0)]), np.column_stack([np.full_like(u, 1.0), u])])
    w = wall_weights(np.vstack([walls, box]), 0.3)
    assert np.all(w[: len(walls)] == 1.0)
    assert np.all(w[len(walls):] == 0.3)


@pytest.mark.slow
def test_interior_weight_changes_the_maps_and_one_is_driftmatch(small_dataset):
    runs, labels = _train(small_dataset, step=2)
    one = FrontierMatchClassifier(calibration="none", interior_weight=1.0, leg_correction=False)
    one.fit(one.prepare(runs), labels)
    plain = DriftMatchClassifier(**{k: v for k, v in one.get_params().items() if k not in ("calibration", "interior_weight")})
    plain.fit(plain.prepare(runs), labels)
    low = FrontierMatchClassifier(calibration="none", interior_weight=0.2, leg_correction=False)
    low.fit(low.prepare(runs), labels)
    test = plain.prepare(small_dataset.runs("test")[::4])
    assert np.array_equal(one.decision_function(test), plain.decision_function(test))
    assert not np.allclose(low.decision_function(test), plain.decision_function(test))
