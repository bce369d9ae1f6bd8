"""The ``[dataset] rotation_error`` switch: three readings of the paper's §2.2.2 rotation corruption."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.generate import generate
from gslbench.datasets.simulator.spec import DatasetSpec

ARRAYS = ("points", "offsets", "point_pose", "poses_true", "poses_dr", "pose_offsets", "labels", "images", "points_true")
#: digest of ARRAYS and spec key of the DIGEST_SPEC dataset, computed on the code before the
#: switch existed (commit ccf73f5): "accumulate" must reproduce them bit for bit
BEFORE_DIGEST = "4f4c79d14067efae528f6199ab5992488b04fbe28031cbb9e328977979055396"
BEFORE_KEY = "5ea52e4100154131"
DIGEST_SPEC = {"train_per_room": 2, "test_per_room": 2, "seed": 3, "start_heading_error_deg": 30.0}


def _digest(spec: DatasetSpec) -> str:
    ds = generate(spec)
    h = hashlib.sha256()
    for name in ARRAYS:
        h.update(name.encode())
        h.update(np.ascontiguousarray(getattr(ds, name)).tobytes())
    return h.hexdigest()


def _heading_errors(spec: DatasetSpec) -> list[np.ndarray]:
    """Per set: believed minus actual heading of every firing, wrapped to [-pi, pi)."""
    ds = generate(spec)
    out = []
    for i in range(ds.n_sets):
        a, b = ds.pose_offsets[i], ds.pose_offsets[i + 1]
        d = ds.poses_dr[a:b, 2] - ds.poses_true[a:b, 2]
        out.append((d + np.pi) % (2 * np.pi) - np.pi)
    return out


@pytest.mark.parametrize("explicit", [False, True])
def test_accumulate_is_bit_identical_to_the_code_before_the_switch(explicit):
    table = DIGEST_SPEC | ({"rotation_error": "accumulate"} if explicit else {})
    spec = DatasetSpec.from_mapping(table)
    assert spec.key() == BEFORE_KEY  # the default stays out of the canonical spec: same caches, same cells
    assert _digest(spec) == BEFORE_DIGEST


def test_the_readings_give_different_datasets():
    base = {"train_per_room": 1, "test_per_room": 0, "seed": 5}
    keys = {m: DatasetSpec.from_mapping(base | {"rotation_error": m}).key() for m in ("accumulate", "per_leg", "per_run")}
    assert len(set(keys.values())) == 3


def test_per_leg_errors_never_exceed_one_turns_range_and_accumulate_does():
    c_r = np.radians(9.0)
    base = {"train_per_room": 1, "test_per_room": 0, "seed": 7}
    per_leg = np.concatenate(_heading_errors(DatasetSpec.from_mapping(base | {"rotation_error": "per_leg"})))
    accumulate = np.concatenate(_heading_errors(DatasetSpec.from_mapping(base)))
    assert np.abs(per_leg).max() <= c_r + 1e-9
    assert np.abs(accumulate).max() > c_r  # 19 turns of errors add up beyond one turn's range
    assert len(np.unique(np.round(per_leg, 12))) > 10  # a fresh error per leg, not one per run


def test_per_run_has_one_heading_error_per_run():
    spec = DatasetSpec.from_mapping({"train_per_room": 1, "test_per_room": 0, "seed": 7, "rotation_error": "per_run"})
    errors = _heading_errors(spec)
    for e in errors:
        np.testing.assert_allclose(e, e[0], atol=1e-9)
        assert abs(e[0]) <= np.radians(9.0) + 1e-9
    assert len({round(float(e[0]), 9) for e in errors}) == len(errors)  # each run draws its own


def test_an_unknown_reading_is_refused_with_the_choices():
    with pytest.raises(InputError, match=r'\[dataset\]\.rotation_error = .per_turn.: must be one of "accumulate", "per_leg", "per_run"'):
        DatasetSpec.from_mapping({"rotation_error": "per_turn"})
