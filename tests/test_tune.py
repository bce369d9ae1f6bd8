"""``gslbench tune``: refuses what it must not run (a reported seed first), gives every method the
same number of trials with the default as trial 0, resumes to the same trials, and reports a
failed trial as a failure."""

from __future__ import annotations

import csv
import json
import shutil
import sqlite3
import textwrap
from pathlib import Path

import pytest

from gslbench.benchmark.cli.main import main
from gslbench.benchmark.harness.config import MethodEntry
from gslbench.benchmark.tuning.space import decode, distributions, encode
from gslbench.benchmark.tuning.study import MethodStudy, Trial, default_inside, trial_seed
from gslbench.methods.search_space import Choice, FloatRange, IntRange

ROOMS = Path(__file__).resolve().parents[1] / "datasets" / "rooms"

#: two built-in rooms, two training runs and one validation run per room: seconds per trial
DATASET = """
[dataset]
rooms = "{rooms}"
train_per_room = 2
test_per_room = 1
seeds = {seeds}
"""


def write_config(tmp_path: Path, methods: str, seeds: str = "[90, 91]", extra: str = "") -> Path:
    rooms = tmp_path / "rooms"
    if not rooms.exists():
        rooms.mkdir()
        for name in ("01-office-a.json", "03-lab-a.json"):
            shutil.copy(ROOMS / name, rooms / name)
    path = tmp_path / "tune.toml"
    path.write_text(textwrap.dedent(DATASET.format(rooms=rooms, seeds=seeds)) + textwrap.dedent(methods) + extra)
    return path


CENTROID = """
[[method]]
name = "nearest-centroid"
"""


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    return err


# ---------------------------------------------------------------------- refusals (exit 2, one line, nothing written)
@pytest.mark.parametrize("seeds, word", [("[0]", "seed 0"), ("[90, 4]", "seed 4")])
def test_a_reported_seed_is_refused(tmp_path, capsys, seeds, word):
    config = write_config(tmp_path, CENTROID, seeds=seeds)
    out = tmp_path / "out"
    assert main(["tune", str(config), "--budget", "2", "--out", str(out)]) == 2
    err = one_line_error(capsys)
    assert word in err and "tuning seed" in err
    assert not out.exists()


@pytest.mark.parametrize("methods, extra, word", [
    ('[[method]]\nname = "nearest-centroid"\nparams = {shrink = [0.1, 0.2]}\n', "", "params.shrink is a list"),
    ('[[method]]\nname = "nearest-centroid"\nparams = {shrink = 0.1, metric = "manhattan"}\n', "", "nothing to search"),
    ('[[method]]\nname = "raises-in-fit"\n', "", "nothing to search"),
    (CENTROID, "\n[robustness]\nsonar = [0.3]\n", "[robustness]"),
])
def test_what_tune_cannot_run_is_refused_in_one_line(tmp_path, capsys, methods, extra, word):
    config = write_config(tmp_path, methods, extra=extra)
    assert main(["tune", str(config), "--budget", "2", "--out", str(tmp_path / "out")]) == 2
    assert word in one_line_error(capsys)
    assert not (tmp_path / "out").exists()


def test_two_entries_of_one_method_need_distinct_labels(tmp_path, capsys):
    config = write_config(tmp_path, CENTROID + '[[method]]\nname = "nearest-centroid"\nparams = {metric = "manhattan"}\n')
    assert main(["tune", str(config), "--budget", "2", "--out", str(tmp_path / "out")]) == 2
    assert "distinct label" in one_line_error(capsys)


def test_a_search_space_without_its_default_is_refused(tmp_path, capsys, monkeypatch):
    from gslbench_plugin_example import NearestCentroid

    monkeypatch.setattr(NearestCentroid, "search_space", {"metric": Choice("manhattan")})
    config = write_config(tmp_path, CENTROID, extra="\n[execution]\njobs = 1\n")
    assert main(["tune", str(config), "--budget", "2", "--out", str(tmp_path / "out")]) == 2
    assert "search_space is not valid (metric: the default 'euclidean'" in one_line_error(capsys)


@pytest.mark.parametrize("budget", ["0", "1001"])
def test_a_budget_out_of_range_is_refused(tmp_path, capsys, budget):
    config = write_config(tmp_path, CENTROID)
    assert main(["tune", str(config), "--budget", budget, "--out", str(tmp_path / "out")]) == 2
    assert "--budget" in one_line_error(capsys)


# ---------------------------------------------------------------------- the rule, unit by unit
def test_the_default_is_trial_0_only_when_it_lies_inside_the_space():
    space = {"k": IntRange(1, 10), "x": FloatRange(0.0, 1.0), "shape": Choice((6, 6), (8, 8))}
    assert default_inside(space, {"k": 3, "x": 0.5, "shape": [8, 8]}) == {"k": 3, "x": 0.5, "shape": (8, 8)}
    rot = {"rot": Choice((), (-10, 10))}
    start = default_inside(rot, {"rot": [-10.0, 10.0]})
    assert start == {"rot": (-10, 10)} and encode(rot["rot"], start["rot"]) in distributions(rot)["rot"].choices
    assert default_inside(space, {"k": 30, "x": 0.5, "shape": (8, 8)}) is None
    assert default_inside(space, {"k": 3, "x": 0.5, "shape": (7, 7)}) is None
    assert default_inside(space, {"k": True, "x": 0.5, "shape": (8, 8)}) is None


def test_a_choice_of_tuples_round_trips_through_the_sampler_encoding():
    space = {"shape": Choice((6, 6), (8, 8)), "rot": Choice((), (-10.0, 10.0))}
    dists = distributions(space)
    for shape in space["shape"].choices:
        assert encode(space["shape"], shape) in dists["shape"].choices
    assert decode(space, {"shape": encode(space["shape"], (8, 8)), "rot": encode(space["rot"], ())}) == \
        {"shape": (8, 8), "rot": ()}


def test_the_best_trial_is_the_highest_ties_to_the_earliest_and_failures_never_win():
    trials = (Trial(0, {"a": 1}, 0.5, {}, "default"), Trial(1, {"a": 2}, None, {}, "sampler", "failed"),
              Trial(2, {"a": 3}, 0.7, {}, "sampler"), Trial(3, {"a": 4}, 0.7, {}, "sampler"))
    study = MethodStudy(MethodEntry("m", {}), {}, trials)
    assert study.best.number == 2 and study.default.number == 0
    assert MethodStudy(MethodEntry("m", {}), {}, trials[1:2]).best is None
    near_chance = Trial(4, {"a": 5}, 0.9, {}, "sampler", None, training_failures=1)
    assert MethodStudy(MethodEntry("m", {}), {}, (*trials, near_chance)).best.number == 2


def test_the_report_names_a_training_failure_and_never_calls_it_the_best(tmp_path):
    from gslbench.benchmark.harness.config import load_config
    from gslbench.benchmark.tuning.report import report_markdown

    config = load_config(write_config(tmp_path, CENTROID))
    trials = (Trial(0, {"shrink": 0.0}, 0.5, {90: 0.5}, "default"),
              Trial(1, {"shrink": 0.5}, 0.12, {90: 0.12}, "sampler", None, training_failures=1))
    text = report_markdown(config, [MethodStudy(MethodEntry("nearest-centroid", {}), {"shrink": FloatRange(0.0, 0.9)}, trials)], 2, None)
    assert "| 1 | sampler | shrink=0.5 | training failure in 1 cell(s) (12.00 %) | 50.00 % |" in text


def test_each_method_and_trial_has_its_own_sampler_seed():
    a, b = MethodEntry("mlp", {}), MethodEntry("kohonen", {})
    seeds = {trial_seed(e, n) for e in (a, b) for n in range(5)}
    assert len(seeds) == 10
    assert trial_seed(a, 3) == trial_seed(MethodEntry("mlp", {}), 3)


# ---------------------------------------------------------------------- a reduced study, end to end
def read_trials(out: Path) -> list[dict]:
    with open(out / "trials.csv", newline="") as f:
        return list(csv.DictReader(f))


def cell_count(out: Path) -> int:
    con = sqlite3.connect(out / "results.sqlite")
    try:
        return con.execute("SELECT count(*) FROM cells").fetchone()[0]
    finally:
        con.close()


@pytest.mark.slow
def test_every_method_gets_the_same_budget_the_default_first_and_a_rerun_resumes_to_the_same_trials(tmp_path, capsys):
    methods = CENTROID + """
[[method]]
name = "nearest-centroid"
label = "centroid-manhattan"
params = {metric = "manhattan"}
"""
    config = write_config(tmp_path, methods)
    out = tmp_path / "out"
    assert main(["tune", str(config), "--budget", "4", "--out", str(out), "--quiet"]) == 0
    trials = read_trials(out)
    by_label: dict[str, list[dict]] = {}
    for row in trials:
        by_label.setdefault(row["label"], []).append(row)
    assert {k: len(v) for k, v in by_label.items()} == {"nearest-centroid": 4, "centroid-manhattan": 4}
    for rows in by_label.values():
        assert rows[0]["origin"] == "default" and all(r["origin"] == "sampler" for r in rows[1:])
        assert all(r["state"] == "ok" and 0.0 <= float(r["accuracy"]) <= 1.0 for r in rows)
        assert set(json.loads(rows[0]["accuracy_per_seed"])) == {"90", "91"}
    assert json.loads(by_label["nearest-centroid"][0]["params"]) == {"metric": "euclidean", "shrink": 0.0}
    assert json.loads(by_label["centroid-manhattan"][0]["params"]) == {"shrink": 0.0}  # metric is fixed, not searched
    # the sampler proposes values inside the space
    assert all(0.0 <= json.loads(r["params"])["shrink"] <= 0.9 for r in trials)
    report = (out / "report.md").read_text()
    assert "4 trials per method" in report and "| nearest-centroid | 4 | 0 |" in report
    n_cells = cell_count(out)
    assert n_cells == len({(r["label"], r["params"]) for r in trials}) * 2  # one cell per distinct trial and seed

    # rerun: the same proposals, every cell already done, the same trials file
    before = (out / "trials.csv").read_bytes()
    capsys.readouterr()
    assert main(["tune", str(config), "--budget", "4", "--out", str(out), "--quiet"]) == 0
    assert (out / "trials.csv").read_bytes() == before
    assert cell_count(out) == n_cells
    assert "0 cells run" in capsys.readouterr().err

    # a larger budget keeps the first four trials and adds one
    assert main(["tune", str(config), "--budget", "5", "--out", str(out), "--quiet"]) == 0
    more = read_trials(out)
    assert len(more) == 10
    assert [r for r in more if int(r["trial"]) < 4] == trials


@pytest.mark.slow
def test_a_failing_trial_is_reported_as_a_failure_not_as_accuracy(tmp_path, capsys, monkeypatch):
    from gslbench_plugin_example import RaisesInFit

    monkeypatch.setattr(RaisesInFit, "search_space", {"message": Choice("this plugin always fails in fit", "fails another")}, raising=False)
    config = write_config(tmp_path, '[[method]]\nname = "raises-in-fit"\n', extra="\n[execution]\njobs = 1\n")
    out = tmp_path / "out"
    assert main(["tune", str(config), "--budget", "2", "--out", str(out), "--quiet"]) == 1
    rows = read_trials(out)
    assert [r["state"] for r in rows] == ["failed", "failed"] and all(r["accuracy"] == "" for r in rows)
    assert rows[0]["origin"] == "default" and all("RuntimeError: " in r["error"] for r in rows)
    assert "every trial failed" in (out / "report.md").read_text()
