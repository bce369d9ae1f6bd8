"""A mixed training set (``[dataset] train_corruption_mix``, issue 26): each training run is the run
a single-corruption dataset of one of the listed corruptions would have made (same streams), the
pick is seeded per run, test sets never change, and a spec without the key keeps its JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.generate import generate
from gslbench.datasets.simulator.source import mix_text
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec

LOW, HIGH = Corruption(0.05, 9.0, 0.05), Corruption(0.15, 18.0, 0.10)
MIX = [{"sonar": 0.05, "rotation_deg": 9.0, "translation": 0.05}, {"sonar": 0.15, "rotation_deg": 18.0, "translation": 0.1}]
TABLE = {"rooms": "builtin", "train_per_room": 3, "test_per_room": 1, "seed": 3}


def _set(ds, i):
    return ds.cloud(i), ds.poses_dr[ds.pose_offsets[i]:ds.pose_offsets[i + 1]]


def test_each_training_run_is_one_of_the_listed_corruptions_runs_and_tests_do_not_change():
    mixed = generate(DatasetSpec.from_mapping({**TABLE, "train_corruption_mix": MIX}))
    low = generate(DatasetSpec.from_mapping(TABLE).replace(train_corruption=LOW))
    high = generate(DatasetSpec.from_mapping(TABLE).replace(train_corruption=HIGH))
    picks = []
    for i in mixed.indices("train"):
        cloud, poses = _set(mixed, i)
        same = [np.array_equal(cloud, _set(d, i)[0]) and np.array_equal(poses, _set(d, i)[1]) for d in (low, high)]
        assert sum(same) == 1, f"training set {i} is neither corruption's run"
        picks.append(same.index(True))
    assert 0 < sum(picks) < len(picks), "a 30-run mix drew one corruption only"
    for i in mixed.indices("test"):
        assert np.array_equal(_set(mixed, i)[0], _set(low, i)[0])
    again = generate(DatasetSpec.from_mapping({**TABLE, "train_corruption_mix": MIX}))
    assert np.array_equal(again.points, mixed.points)


def test_the_mix_parses_to_its_widest_ranges_and_keys_only_when_given():
    spec = DatasetSpec.from_mapping({"train_corruption_mix": [*MIX, {"sonar": 0.3, "rotation_deg": 0.0, "translation": 0.0}]})
    assert spec.train_corruption == Corruption(0.3, 18.0, 0.1)
    assert len(spec.train_corruption_mix) == 3
    assert json.loads(spec.canonical_json())["train_corruption_mix"][0] == MIX[0]
    assert "train_corruption_mix" not in json.loads(DatasetSpec().canonical_json())
    assert mix_text(spec).startswith("0.05/9°/0.05; 0.15/18°/0.1") and mix_text(DatasetSpec()) is None
    assert DatasetSpec.from_mapping(spec.to_dict()) == spec  # a spec's own dict reads back (round trip)


@pytest.mark.parametrize("table, word", [
    ({"train_corruption_mix": MIX[:1]}, "at least two"),
    ({"train_corruption_mix": "low"}, "at least two"),
    ({"train_corruption_mix": [MIX[0], MIX[0]]}, "twice"),
    ({"train_corruption_mix": MIX, "train_corruption": MIX[0]}, "not both"),  # not the mix's widest ranges
    ({"train_corruption_mix": [MIX[0], {"sonar": 2.0}]}, "train_corruption_mix[1].sonar"),
    ({"train_corruption_mix": [MIX[0], {"noise": 0.1}]}, "unknown key"),
])
def test_a_bad_mix_is_refused_in_one_line(table, word):
    with pytest.raises(InputError, match=None) as info:
        DatasetSpec.from_mapping(table)
    assert word in str(info.value) and "\n" not in str(info.value)


def test_the_buildings_source_mixes_its_training_runs_too(tmp_path):
    from building_maps import two_offices, write_building
    from gslbench.datasets.buildings.generate import generate_buildings
    from gslbench.datasets.buildings.spec import BuildingsSpec

    rooms, occupancy = two_offices()
    folder = write_building(tmp_path / "offices", rooms, occupancy)
    table = {"buildings": str(folder), "train_per_room": 6, "test_per_room": 1}
    mixed = generate_buildings(BuildingsSpec.from_mapping({**table, "train_corruption_mix": MIX}))
    singles = [generate_buildings(BuildingsSpec.from_mapping({**table, "train_corruption": m})) for m in MIX]
    picks = [[np.array_equal(mixed.cloud(i), s.cloud(i)) for s in singles].index(True) for i in mixed.indices("train")]
    assert 0 < sum(picks) < len(picks)
    assert all(np.array_equal(mixed.cloud(i), singles[0].cloud(i)) for i in mixed.indices("test"))
