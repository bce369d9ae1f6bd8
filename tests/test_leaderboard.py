"""``gslbench leaderboard``: reports/README.md, the best variant of every report folder, linked."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pandas as pd
import pytest

from gslbench.benchmark.cli.leaderboard_command import leaderboard
from gslbench.benchmark.cli.main import main
from report_fixture import build_fixture

REPORTS = Path(__file__).resolve().parents[1] / "reports"


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("reports")
    for name in ("alpha", "beta"):  # the leaderboard reads a report's title and commit line only
        build_fixture(root / name)
        (root / name / "report.md").write_text(f"# gslbench report: Study {name}\n\n- git commit `abc1234`.\n")
    (root / "not-a-report").mkdir()
    return root


def test_one_linked_row_per_report_folder_with_its_best_variant(reports):
    text = leaderboard(reports)
    rows = [line for line in text.splitlines() if line.startswith("| [")]
    assert [r.split("]")[0] for r in rows] == ["| [alpha", "| [beta"]
    assert "(alpha/report.md) | Study alpha |" in rows[0]
    # the best variant by an independent computation; the runner-up is another method's best
    con = sqlite3.connect(reports / "alpha" / "results.sqlite")
    test = pd.read_sql("SELECT * FROM results WHERE condition = 'test' AND status = 'ok'", con)
    con.close()
    means = test.groupby("variant")["accuracy"].mean().sort_values(ascending=False)
    assert means.iloc[0] > means.iloc[1]  # no tie in the fixture
    best = means.index[0]
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells[2] == f"**{best}**" and cells[-1] == "`abc1234`"
    assert cells[6].split(" (")[0].split()[0] != best.split()[0]


def test_the_command_writes_reports_readme_and_refuses_other_extensions(reports, capsys):
    assert main(["leaderboard", str(reports)]) == 0
    assert (reports / "README.md").read_text(encoding="utf-8") == leaderboard(reports)
    assert main(["leaderboard", str(reports), "--out", str(reports / "board.html")]) == 2
    assert "give a path ending in .md" in capsys.readouterr().err


def test_a_folder_without_reports_is_refused(tmp_path, capsys):
    assert main(["leaderboard", str(tmp_path)]) == 2
    assert "no subfolder with report.md and results.csv" in capsys.readouterr().err


def test_the_committed_leaderboard_is_current():
    if not (REPORTS / "README.md").is_file():
        pytest.skip("reports/README.md is not in this checkout")
    assert (REPORTS / "README.md").read_text(encoding="utf-8") == leaderboard(REPORTS), (
        "reports/README.md is stale: run `gslbench leaderboard reports` after regenerating a report")


def test_the_leaderboard_replaces_a_link_and_never_writes_through_it(reports, tmp_path):
    outside = tmp_path / "outside.md"
    outside.write_text("not gslbench's\n", encoding="utf-8")
    target = reports / "linked.md"
    target.symlink_to(outside)
    try:
        assert main(["leaderboard", str(reports), "--out", str(target)]) == 0
        assert outside.read_text(encoding="utf-8") == "not gslbench's\n"  # the file the link named is untouched
        assert not target.is_symlink() and target.read_text(encoding="utf-8") == leaderboard(reports)
        assert not [p for p in reports.iterdir() if p.name.startswith(".linked.md.")]  # no temporary left
    finally:
        target.unlink()
