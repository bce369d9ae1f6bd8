"""Fault injection on the commands (issue 21, cases 6, 12-15, and the hand-edited accuracy):
``--wait``, ``generate`` on buildings, hand-edited result rows read by ``compare``, ``table`` and
``report``, errors without a file name, and building names in markdown. Each refused input is
one line naming the file or option and the fix, exit 2, nothing lost; each test writes its own
files under tmp_path."""

from __future__ import annotations

import csv
import errno
import hashlib
import io
import os
import shutil
import sqlite3
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from building_maps import two_offices, write_building
from gslbench.benchmark.cli.main import main
from gslbench.benchmark.harness.lock import out_lock
from gslbench.datasets import safe_io

SMALL = '[dataset]\ntrain_per_room = 1\ntest_per_room = 1\nseeds = [0]\n[[method]]\nname = "nearest-centroid"\n'
#: a building folder name with a pipe, raw HTML and a newline (all legal in a Linux file name)
ODD_NAME = "lab|2 <img src=x onerror=alert(1)>\nwing"
BUILDINGS = ('[dataset]\nsource = "buildings"\nbuildings = "maps"\ntrain_per_room = 1\ntest_per_room = 1\nseeds = [0]\n'
             '[[method]]\nname = "nearest-centroid"\n')


def gsl(capsys, *argv: object) -> tuple[int, str, str]:
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def one_line(err: str, *words: str) -> None:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, err


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def finished_once(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("finished")
    (folder / "small.toml").write_text(SMALL)
    out = folder / "out"
    assert main(["run", str(folder / "small.toml"), "--out", str(out), "--quiet", "--no-report"]) == 0
    return out


@pytest.fixture
def finished(finished_once, tmp_path) -> Path:
    return Path(shutil.copytree(finished_once, tmp_path / "out"))


# ---------------------------------------------------------------- 6: --wait
@pytest.mark.parametrize("wait", ["nan", "inf", "-1", "1e9"])
def test_6_a_wait_that_never_ends_is_refused_at_once(tmp_path, capsys, wait):
    (tmp_path / "small.toml").write_text(SMALL)
    out = tmp_path / "out"
    out.mkdir()
    release = threading.Event()
    held = threading.Event()

    def hold() -> None:
        with out_lock(out):
            held.set()
            release.wait(30)

    holder = threading.Thread(target=hold)
    holder.start()
    try:
        held.wait(10)
        started = time.perf_counter()
        status, _, err = gsl(capsys, "run", tmp_path / "small.toml", "--out", out, "--wait", wait)
        assert time.perf_counter() - started < 10
    finally:
        release.set()
        holder.join()
    assert status == 2
    one_line(err, f"--wait = {float(wait)!r}", "must be a number in [0, 604800]")
    assert sorted(p.name for p in out.iterdir()) == [".gslbench.lock"]  # nothing else written


# ---------------------------------------------------------------- 12: generate on buildings
def test_12_generate_on_a_buildings_config_works(tmp_path, capsys):
    rooms, occ = two_offices()
    write_building(tmp_path / "maps" / "b1", rooms, occ)
    (tmp_path / "b.toml").write_text(BUILDINGS)
    status, out, err = gsl(capsys, "generate", tmp_path / "b.toml", "--out", tmp_path / "b.npz")
    assert status == 0, err
    assert "b1/room-01, b1/room-02" in out and "wrote" in out
    with np.load(tmp_path / "b.npz", allow_pickle=False) as data:
        assert list(data["rooms"]) == ["b1/room-01", "b1/room-02"] and len(data["labels"]) == 4


# ---------------------------------------------------------------- 13 and the note: hand-edited rows
def _edit_db(out: Path, column: str, value: object) -> None:
    with sqlite3.connect(out / "results.sqlite") as con:
        con.execute(f"UPDATE results SET {column} = ? WHERE rowid = (SELECT min(rowid) FROM results WHERE status = 'ok')",
                    (value,))


def _edit_csv(out: Path, column: str, value: str) -> None:
    path = out / "results.csv"
    rows = list(csv.reader(io.StringIO(path.read_text())))
    index = rows[0].index(column)
    first = next(r for r in rows[1:] if r[rows[0].index("status")] == "ok")
    first[index] = value
    text = io.StringIO(newline="")
    csv.writer(text).writerows(rows)
    path.write_text(text.getvalue())


EDITS = {
    "y_pred not JSON": ("y_pred", "[0, 1", "column y_pred: not JSON"),
    "y_pred a label too large": ("y_pred", "[99, 0, 0, 0, 0, 0, 0, 0, 0, 0]", "column y_pred: a label outside"),
    "y_pred too short": ("y_pred", "[0]", "column y_pred: 1 labels for"),
    "y_pred not labels": ("y_pred", '["a", 1]', "column y_pred: not a list of integer labels"),
    "y_pred booleans": ("y_pred", "[true, 0, 0, 0, 0, 0, 0, 0, 0, 0]", "column y_pred: not a list of integer labels"),
    "rooms not a list": ("rooms", '"office-a"', "column rooms: not a JSON list"),
    "rooms emptied": ("rooms", "[]", "column y_true: a label outside"),
    "accuracy 0.99": ("accuracy", "0.99", "column accuracy: 0.99, but its y_true and y_pred give"),
}


@pytest.mark.parametrize("case", sorted(EDITS))
def test_13_report_on_a_hand_edited_sqlite_row_is_one_line(finished, capsys, case):
    column, value, words = EDITS[case]
    _edit_db(finished, column, float(value) if column == "accuracy" else value)
    before = digest(finished / "results.sqlite")
    status, _, err = gsl(capsys, "report", finished)
    assert status == 2
    one_line(err, str(finished / "results.sqlite"), "table results, row nearest-centroid seed 0", words,
             "edited by hand: restore it")
    assert digest(finished / "results.sqlite") == before and not (finished / "report.md").exists()


@pytest.mark.parametrize("command", ["compare", "table-room", "table-method", "leaderboard"])
@pytest.mark.parametrize("case", ["y_pred not JSON", "rooms not a list", "accuracy 0.99"])
def test_13_compare_and_table_on_a_hand_edited_csv_are_one_line(finished_once, tmp_path, capsys, command, case):
    column, value, words = EDITS[case]
    reports = tmp_path / "reports"
    edited = Path(shutil.copytree(finished_once, reports / "edited"))
    (edited / "results.sqlite").unlink()  # a committed report folder: the CSV alone
    _edit_csv(edited, column, value)
    (edited / "report.md").write_text("# A report\n")  # the leaderboard lists folders with a report
    argv = {"compare": ["compare", edited, finished_once], "table-room": ["table", edited, "--by", "room"],
            "table-method": ["table", edited], "leaderboard": ["leaderboard", reports]}[command]
    status, out, err = gsl(capsys, *argv)
    assert status == 2 and out == ""
    one_line(err, str(edited / "results.csv"), words)
    assert not (reports / "README.md").exists()


def test_13_the_unedited_results_still_read(finished, capsys):
    assert gsl(capsys, "compare", finished, finished)[0] == 0
    assert gsl(capsys, "table", finished, "--by", "room")[0] == 0


# ---------------------------------------------------------------- 14: errors without a file name
def test_14_a_fifo_at_the_lock_file_is_named(tmp_path, capsys):
    (tmp_path / "small.toml").write_text(SMALL)
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / ".gslbench.lock")
    status, _, err = gsl(capsys, "run", tmp_path / "small.toml", "--out", out)
    assert status == 2
    one_line(err, f"{out / '.gslbench.lock'}: is not a regular file", "remove it")
    assert sorted(p.name for p in out.iterdir()) == [".gslbench.lock"]


def _disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")  # as a failed write: no file name


def test_14_a_failed_write_names_its_file_and_leaves_no_temporary(tmp_path):
    with pytest.raises(OSError) as caught:
        safe_io.atomic_write(tmp_path / "a.txt", _disk_full)
    assert caught.value.filename == str(tmp_path / "a.txt") and caught.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


def test_14_disk_full_while_writing_the_report_names_the_file(finished, capsys, monkeypatch):
    monkeypatch.setattr(safe_io.os, "fchmod", _disk_full)  # inside atomic_write, before the content
    status, _, err = gsl(capsys, "report", finished)
    assert status == 2
    one_line(err, f"error: {finished}{os.sep}", ": No space left on device", "free space")  # the file it was writing
    assert "error::" not in err
    assert not [p for p in finished.rglob("*.tmp")]


def test_14_disk_full_while_appending_to_the_run_log_names_the_file(tmp_path, capsys, monkeypatch):
    from gslbench.benchmark.harness import logs

    (tmp_path / "small.toml").write_text(SMALL)
    monkeypatch.setattr(logs.os, "write", _disk_full)
    status, _, err = gsl(capsys, "run", tmp_path / "small.toml", "--out", tmp_path / "out", "--no-report")
    assert status == 2
    one_line(err, "run.log: No space left on device")


# ---------------------------------------------------------------- 15: building names in markdown
@pytest.fixture(scope="module")
def odd_building_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("odd")
    rooms, occ = two_offices()
    write_building(folder / "maps" / ODD_NAME, rooms, occ)
    (folder / "b.toml").write_text(BUILDINGS)
    out = folder / "out"
    assert main(["run", str(folder / "b.toml"), "--out", str(out), "--quiet"]) == 0
    return out


def _table_rows(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("|")]


def _cells(line: str) -> int:
    return len([c for c in line.replace("\\|", "").split("|")]) - 2


def test_15_a_building_name_cannot_break_or_inject_into_the_report(odd_building_run):
    text = (odd_building_run / "report.md").read_text()
    section = text[text.index("## Buildings"):]
    section = section[: section.find("\n## ", 1)] if "\n## " in section[1:] else section
    assert "<img" not in text and "lab\\|2 &lt;img src=x onerror=alert(1)&gt; wing" in section
    for table in section.split("\n\n"):
        rows = _table_rows(table)
        if rows:
            assert len({_cells(r) for r in rows}) == 1, table  # no row split by the name
    for link in [line for line in text.splitlines() if line.startswith("![")]:
        assert "\n" not in link and "|" not in link.split("](")[1], link  # figure files named safely


def test_15_table_md_escapes_the_building_name(odd_building_run, capsys):
    for by in ("room", "method", "condition"):
        status, out, err = gsl(capsys, "table", odd_building_run, "--by", by)
        assert status == 0, err
        assert "<img" not in out
        rows = _table_rows(out)
        assert len({_cells(r) for r in rows}) == 1, out
    status, out, _ = gsl(capsys, "table", odd_building_run, "--by", "room")
    assert "lab\\|2 &lt;img src=x onerror=alert(1)&gt; wing/room-01" in out
