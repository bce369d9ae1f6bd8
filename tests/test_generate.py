"""Datasets from specs: determinism, paired draws, the npz format, the cache, furniture changes."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from gslbench.datasets.characters import room_character
from gslbench.datasets.dataset import Dataset
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.generate import generate, simulate_sets
from gslbench.datasets.rooms import parse_room
from gslbench.datasets.safe_io import atomic_write
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec

ARRAYS = ("points", "offsets", "point_pose", "poses_true", "poses_dr", "pose_offsets", "labels", "split", "rooms", "images", "points_true")
TINY = DatasetSpec(train_per_room=1, test_per_room=2, seed=4)


def _equal(a: Dataset, b: Dataset) -> bool:
    return all(np.array_equal(getattr(a, n), getattr(b, n)) for n in ARRAYS) and a.spec_json == b.spec_json


def test_layout_of_the_small_dataset(small_dataset, small_spec):
    ds = small_dataset
    assert ds.n_sets == 80 and len(ds.rooms) == 10
    assert list(ds.split[:40]) == ["train"] * 40 and list(ds.split[40:]) == ["test"] * 40
    np.testing.assert_array_equal(ds.labels[:40], np.repeat(np.arange(10), 4))
    assert ds.offsets[0] == 0 and ds.offsets[-1] == len(ds.points) and np.all(np.diff(ds.offsets) > 100)
    assert ds.pose_offsets[-1] == len(ds.poses_true) == len(ds.poses_dr)
    assert ds.images.shape == (80, 29, 29) and ds.images.dtype == np.uint8
    assert json.loads(ds.spec_json) == small_spec.to_dict()
    for i in (0, 41, 79):
        np.testing.assert_array_equal(ds.images[i], room_character(ds.cloud(i))[0])
        run = ds.run(i)
        assert run.point_pose.min() >= 0 and run.point_pose.max() < len(run.poses_dr)
        np.testing.assert_allclose(run.poses_dr[0, :2], 0.0)  # the lost robot's frame starts at its start
    assert len(ds.runs("test")) == 40


def test_same_spec_same_arrays_other_seed_other_arrays(small_dataset, small_spec):
    assert _equal(small_dataset, generate(small_spec))
    other = generate(small_spec.replace(seed=1))
    assert not np.array_equal(other.poses_true, small_dataset.poses_true[: len(other.poses_true)])


def test_changing_test_corruption_keeps_training_sets_and_test_choices():
    a = generate(TINY)
    b = generate(TINY.replace(test_corruption=Corruption(0.3, 36.0, 0.2)))
    train = a.indices("train")
    t0, t1 = a.offsets[train[-1] + 1], a.pose_offsets[train[-1] + 1]
    np.testing.assert_array_equal(a.points[:t0], b.points[:t0])
    np.testing.assert_array_equal(a.poses_true[:t1], b.poses_true[:t1])
    # test sets: same random start poses (paired draws), different corruption
    for i in a.indices("test"):
        np.testing.assert_array_equal(a.true_poses(i)[0], b.true_poses(i)[0])
    assert not np.array_equal(a.points[t0:], b.points[t0 : len(a.points)])


def test_split_subset_equals_the_full_dataset_part():
    full = generate(TINY)
    test_only = generate(TINY, splits=("test",))
    assert list(test_only.split) == ["test"] * 20
    first = full.indices("test")[0]
    np.testing.assert_array_equal(test_only.points, full.points[full.offsets[first]:])
    np.testing.assert_array_equal(test_only.images, full.images[first:])
    with pytest.raises(InputError, match="split 'val'"):
        generate(TINY, splits=("val",))


def test_npz_round_trip(tmp_path, small_dataset):
    path = tmp_path / "d.npz"
    atomic_write(path, small_dataset.save_npz, root=tmp_path)
    with pytest.raises(TypeError, match="atomic_write"):
        small_dataset.save_npz(tmp_path / "bypass.npz")  # a path is refused: every write goes through safe_io
    assert not (tmp_path / "bypass.npz").exists()
    with np.load(path, allow_pickle=False) as npz:  # plain numpy, no pickle
        assert {"points", "offsets", "point_pose", "poses_true", "poses_dr", "pose_offsets",
                "labels", "split", "rooms", "images", "spec", "points_true"} <= set(npz.files)
    assert _equal(Dataset.load_npz(path), small_dataset)


def _room_json(room) -> str:
    return json.dumps({"name": room.name, "boundary": room.boundary.tolist(), "obstacles": [o.tolist() for o in room.obstacles]})


def test_test_furniture_shift_moves_only_test_obstacles_validly():
    spec = TINY.replace(test_furniture_shift_m=0.5)
    base = {(s, r, k): run for s, r, k, run in simulate_sets(TINY)}
    moved_any = False
    for split, r, k, run in simulate_sets(spec):
        original = base[(split, r, k)].room
        if split == "train":
            assert all(np.array_equal(o, p) for o, p in zip(run.room.obstacles, original.obstacles))
            np.testing.assert_array_equal(run.points, base[(split, r, k)].points)
            continue
        parse_room(_room_json(run.room), "moved.json")  # still a valid room file
        assert len(run.room.obstacles) == len(original.obstacles)
        for new, old in zip(run.room.obstacles, original.obstacles):
            shift = new - old
            np.testing.assert_allclose(shift, shift[:1].repeat(len(shift), axis=0))  # a translation
            assert np.hypot(*shift[0]) <= 0.5 + 1e-12
            moved_any |= bool(np.hypot(*shift[0]) > 0)
    assert moved_any


def test_test_furniture_remove_all():
    spec = TINY.replace(test_furniture_remove=1.0)
    for split, _, _, run in simulate_sets(spec):
        if split == "test":
            assert run.room.obstacles == ()
        else:
            assert len(run.room.obstacles) > 0  # every built-in room has furniture


@pytest.mark.parametrize("key, value", [("test_furniture_shift_m", -0.1), ("test_furniture_remove", 1.5), ("test_furniture_remove", "x")])
def test_spec_validates_furniture_options(key, value):
    with pytest.raises(InputError, match=f"\\[dataset\\].{key}"):
        DatasetSpec.from_mapping({key: value})


def test_spec_accepts_furniture_options_and_keys_them():
    spec = DatasetSpec.from_mapping({"test_furniture_shift_m": 0.3, "test_furniture_remove": 0.2})
    assert spec.test_furniture_shift_m == 0.3 and spec.test_furniture_remove == 0.2
    assert spec.key() != DatasetSpec().key()


def test_user_room_folder(tmp_path):
    for name, w in (("a", 5.0), ("b", 7.0)):
        (tmp_path / f"{name}.json").write_text(json.dumps({"name": name, "boundary": [[0, 0], [w, 0], [w, 4], [0, 4]]}))
    ds = generate(DatasetSpec(rooms=str(tmp_path), train_per_room=2, test_per_room=1))
    assert list(ds.rooms) == ["a", "b"] and ds.n_sets == 6
    # the 7 m room's character is wider than the 5 m one's
    width = [np.flatnonzero(ds.images[i].any(axis=0)).max() for i in range(4)]
    assert max(width[:2]) < min(width[2:])


def test_room_without_free_space_is_refused(tmp_path):
    (tmp_path / "tiny.json").write_text(json.dumps({"name": "closet", "boundary": [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]]}))
    with pytest.raises(InputError, match="tiny.json: boundary: no free space"):
        generate(DatasetSpec(rooms=str(tmp_path), train_per_room=1, test_per_room=1))


def test_room_models_are_built_once_per_room_and_radius_and_change_nothing(monkeypatch):
    from gslbench.datasets.rooms import load_rooms
    from gslbench.datasets.simulator import generate as gen

    monkeypatch.setattr(gen, "_MODELS", {})
    cold = generate(TINY)
    assert len(gen._MODELS) == 10  # the ten built-in rooms, one radius
    first, again = load_rooms("builtin")[0], load_rooms("builtin")[0]  # equal rooms, other objects
    assert gen.room_model(first, 0.25) is gen.room_model(again, 0.25)
    assert gen.room_model(first, 0.3) is not gen.room_model(first, 0.25)
    moved = dataclasses.replace(first, boundary=first.boundary + 0.5)
    assert gen.room_model(moved, 0.25) is not gen.room_model(first, 0.25)
    assert _equal(cold, generate(TINY))  # warm: the same arrays
    monkeypatch.setattr(gen, "MODEL_CACHE_SIZE", 3)
    gen.room_model(moved, 0.4)
    assert len(gen._MODELS) <= 3
