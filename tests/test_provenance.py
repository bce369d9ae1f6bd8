"""The git commit a run records: ``-dirty`` for edited code, not for rewritten reports."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from gslbench.benchmark.harness.provenance import git_commit

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _git(repo: Path, *args: str) -> None:
    subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True)


@pytest.fixture
def repo(tmp_path: Path) -> Path:
    _git(tmp_path, "init", "-q")
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "reports" / "paper").mkdir(parents=True)
    (tmp_path / "reports" / "paper" / "report.md").write_text("old\n")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "init")
    return tmp_path


def test_clean_checkout_names_the_commit(repo: Path) -> None:
    commit = git_commit(repo)
    assert commit is not None and len(commit) == 40 and not commit.endswith("-dirty")


def test_rewritten_report_does_not_make_it_dirty(repo: Path) -> None:
    (repo / "reports" / "paper" / "report.md").write_text("regenerated\n")
    assert not git_commit(repo).endswith("-dirty")


def test_edited_code_makes_it_dirty(repo: Path) -> None:
    (repo / "code.py").write_text("x = 2\n")
    assert git_commit(repo).endswith("-dirty")


def test_dirty_from_a_subfolder_too(repo: Path) -> None:
    (repo / "code.py").write_text("x = 2\n")
    assert git_commit(repo / "reports" / "paper").endswith("-dirty")


def test_outside_git_is_none(tmp_path: Path) -> None:
    assert git_commit(tmp_path / "nowhere") is None
