"""``gslbench generate`` and ``gslbench show``."""

from __future__ import annotations

import numpy as np
import pytest

from gslbench.benchmark.cli.main import main
from gslbench.benchmark.cli.dataset_commands import generate_command, misplacement, read_dataset_spec, show_command, summary_table
from gslbench.datasets.dataset import Dataset
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec

CONFIG = """
[dataset]
train_per_room = 1
test_per_room = 2
seed = 3
test_corruption = {sonar = 0.1, rotation_deg = 10.0, translation = 0.05}

[dataset.sonar]
transducers = 16

[[method]]
name = "rfnn"
"""


def test_generate_command_writes_npz_and_prints_summary(tmp_path, capsys):
    config = tmp_path / "c.toml"
    config.write_text(CONFIG)
    out = tmp_path / "out" / "d.npz"
    assert main(["generate", str(config), "--out", str(out)]) == 0
    ds = Dataset.load_npz(out)
    assert ds.n_sets == 30 and ds.spec_dict()["sonar"]["transducers"] == 16
    text = capsys.readouterr().out
    for word in ("train", "test", "points/set", "pixels lit", "dropped", "miss med m", "miss p90 m", "0.1 / 10° / 0.05"):
        assert word in text
    assert len(text.splitlines()) < 25  # one screen


def test_misplacement_grows_with_corruption(small_dataset):
    train = misplacement(small_dataset, small_dataset.indices("train"))
    test = misplacement(small_dataset, small_dataset.indices("test"))
    assert 0 < np.median(train) < np.median(test)
    assert "miss p90 m" in summary_table(small_dataset)


def test_misplacement_is_zero_without_corruption():
    from gslbench.datasets.simulator.generate import generate

    ds = generate(DatasetSpec(train_per_room=1, test_per_room=0, train_corruption=Corruption()))
    assert misplacement(ds, ds.indices("train")).max() < 1e-9


def test_bad_configs(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[dataset\n")
    with pytest.raises(InputError, match="not valid TOML"):
        read_dataset_spec(bad)
    bad.write_text("[dataset]\ntrain_per_room = -1\n")
    assert main(["generate", str(bad), "--out", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err
    assert "train_per_room" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(InputError, match="must end in .npz"):
        generate_command(None, tmp_path / "x.csv")
    assert read_dataset_spec(None) == DatasetSpec()


def test_show_command_draws_png(tmp_path, capsys):
    out = tmp_path / "room.png"
    assert show_command("l-shaped", out=out) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    assert str(out) in capsys.readouterr().out


def test_show_unknown_room_is_bad_input(tmp_path, capsys):
    assert main(["show", "kitchen", "--out", str(tmp_path / "never.png")]) == 2
    assert "kitchen" in capsys.readouterr().err


def test_generate_takes_the_configs_first_seed_and_ignores_harness_keys(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text('[dataset]\nseeds = [3, 4]\ntrain_per_room = 1\ntest_per_room = 1\nunknown_rooms = ["storage"]\n')
    out = tmp_path / "d.npz"
    assert main(["generate", str(config), "--out", str(out)]) == 0
    assert Dataset.load_npz(out).spec_dict()["seed"] == 3
