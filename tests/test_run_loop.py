"""The plugin development loop of ``gslbench run``: ``--method``, ``--fail-fast``,
``OUT/errors.log`` (full tracebacks) and ``OUT/run.log`` (skip reasons, every cell)."""

from __future__ import annotations

import sqlite3
import textwrap
from pathlib import Path

import pytest

from gslbench.benchmark.cli.main import main

CONFIG = """
[dataset]
train_per_room = 2
test_per_room = 1
seeds = [0, 1]

[[method]]
name = "raises-in-fit"
params = {message = "boom from the plugin"}

[[method]]
name = "nearest-centroid"
params = {metric = ["euclidean", "chebyshev"]}

[execution]
jobs = JOBS
"""


def write_config(tmp_path: Path, jobs: int = 1) -> Path:
    path = tmp_path / "plugin.toml"
    path.write_text(textwrap.dedent(CONFIG.replace("JOBS", str(jobs))))
    return path


@pytest.mark.slow
def test_logs_hold_skip_reasons_every_cell_and_full_tracebacks(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(write_config(tmp_path)), "--out", str(out), "--quiet", "--no-report"]) == 1
    err = capsys.readouterr().err
    assert f"skip reasons in {out / 'run.log'}" in err
    assert f"tracebacks in {out / 'errors.log'}" in err and f"log: {out / 'run.log'}" in err
    log = (out / "run.log").read_text()
    assert log.count("skipped nearest-centroid metric=\"chebyshev\"") == 2
    con = sqlite3.connect(out / "results.sqlite")
    reasons = {e for (e,) in con.execute("SELECT error FROM results WHERE status = 'skipped'")}
    con.close()
    assert len(reasons) == 1 and "chebyshev" in next(iter(reasons))
    assert log.count(f": {next(iter(reasons))}\n") == 2  # the method's own reason, in full
    assert log.count(" failed raises-in-fit message=\"boom from the plugin\"") == 2
    assert log.count(" done nearest-centroid metric=\"euclidean\"") == 2
    errors = (out / "errors.log").read_text()
    assert errors.count("Traceback (most recent call last):") == 2
    assert errors.count("\nRuntimeError: boom from the plugin\n\n") == 2  # each traceback ends with the error
    assert "in fit\n    raise RuntimeError(self.message)" in errors
    # the CSV and the database keep one line per failure; no traceback there
    con = sqlite3.connect(out / "results.sqlite")
    stored = [e for (e,) in con.execute("SELECT error FROM results WHERE status = 'failed'")]
    assert len(stored) == 2 and all("\n" not in e and "Traceback" not in e for e in stored)
    # a rerun appends: the earlier run's lines stay
    assert main(["run", str(write_config(tmp_path)), "--out", str(out), "--quiet", "--no-report"]) == 1
    assert (out / "errors.log").read_text().count("Traceback (most recent call last):") == 4
    assert (out / "run.log").read_text().startswith(log)


@pytest.mark.slow
@pytest.mark.parametrize("jobs", [1, 2])
def test_fail_fast_stops_at_the_first_failure_with_its_traceback(tmp_path, capsys, jobs):
    out = tmp_path / "out"
    args = ["run", str(write_config(tmp_path, jobs)), "--out", str(out), "--quiet", "--fail-fast", "--method", "raises-in-fit"]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "2 cells (--method raises-in-fit)" in err
    assert "--fail-fast: raises-in-fit message=\"boom from the plugin\" seed=" in err
    assert "Traceback (most recent call last):" in err and "RuntimeError: boom from the plugin" in err
    assert not (out / "report.md").exists()
    con = sqlite3.connect(out / "results.sqlite")
    methods = {m for (m,) in con.execute("SELECT method FROM results")}
    assert methods == {"raises-in-fit"}  # --method: the other entry never ran
    assert (out / "results.csv").is_file()
    if jobs == 1:  # in this process: stopped after the first of the two cells
        assert con.execute("SELECT count(*) FROM results").fetchone()[0] == 1


def test_an_unknown_method_name_is_refused_in_one_line(tmp_path, capsys):
    assert main(["run", str(write_config(tmp_path)), "--out", str(tmp_path / "out"), "--method", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("has no [[method]] of that name; choose one of: raises-in-fit, nearest-centroid")
    assert len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", ["run.log", "errors.log"])
def test_a_log_that_is_a_link_is_refused_and_its_target_untouched(tmp_path, name):
    from gslbench.benchmark.harness.logs import RunLogs
    from gslbench.datasets.errors import InputError

    out, outside = tmp_path / "out", tmp_path / "outside.txt"
    out.mkdir()
    outside.write_text("not gslbench's\n")
    (out / name).symlink_to(outside)
    with pytest.raises(InputError, match=f"{name}: is a symbolic link"):
        RunLogs(out, "r1")
    (out / name).unlink()
    logs = RunLogs(out, "r1")
    (out / name).symlink_to(outside)  # planted after the run started: the append is refused as well
    with pytest.raises(InputError, match="is a symbolic link"):
        logs.failed("v", 0, "cell", "boom", "Traceback ...\n")
    assert outside.read_text() == "not gslbench's\n"


def test_logs_append_whole_records(tmp_path):
    from gslbench.benchmark.harness.logs import RunLogs

    logs = RunLogs(tmp_path, "r1")
    logs.line("first\nline")
    RunLogs(tmp_path, "r2").skipped("v", 1, "cell", "a reason")
    lines = (tmp_path / "run.log").read_text().splitlines()
    assert len(lines) == 2 and lines[0].endswith("r1 first line") and " r2 skipped v seed=1 (cell cell): a reason" in lines[1]


def test_a_run_into_an_out_whose_log_is_a_link_exits_2_and_writes_nothing_through_it(tmp_path, capsys):
    out, outside = tmp_path / "out", tmp_path / "outside.txt"
    out.mkdir()
    outside.write_text("not gslbench's\n")
    (out / "run.log").symlink_to(outside)
    assert main(["run", str(write_config(tmp_path)), "--out", str(out), "--quiet", "--no-report"]) == 2
    assert "run.log: is a symbolic link" in capsys.readouterr().err
    assert outside.read_text() == "not gslbench's\n"
