"""Studies as units: every shipped config loads, configs and reports mirror one to one, and the
wheel ships every config (docs/reference/config.md, "Configs and reports mirror one to one").

A config ``benchmark/configs/<path>.toml`` has its report at ``reports/<path>/`` (a folder with
``report.md`` and ``results.csv``), and every such report folder has its config. The exceptions
are explicit:

- :data:`PENDING`: configs whose full protocol has not been run yet; each has no report, and the
  test fails once one gets a report (then take it off the list);
- :data:`SUMMARIES`: folders that summarise the reports of their group's configs (written by a
  command named in their report.md), not the report of one config.
"""

from __future__ import annotations

import tomllib
import zipfile
from pathlib import Path

import pytest

from gslbench.benchmark.harness.config import load_config

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "benchmark" / "configs"
REPORTS = ROOT / "reports"

#: config (under benchmark/configs, without .toml) -> why it has no report
PENDING = {
}
#: report folder (under reports) -> the command that writes it from its group's reports
SUMMARIES = {
    "studies/frontier": "python -m gslbench.benchmark.report.frontier reports/studies/frontier --baseline driftmatch",
    "studies/segmentation/scores": "gslbench segment-score ../shared/buildings --select",
    "studies/paper/regimes": "gslbench table reports/paper reports/studies/paper/train_at_test reports/studies/paper/mixed_training --by method",
}


def shipped_configs() -> list[str]:
    return sorted(str(p.relative_to(CONFIGS).with_suffix("")) for p in CONFIGS.rglob("*.toml"))


def report_folders() -> list[str]:
    return sorted(str(p.parent.relative_to(REPORTS)) for p in REPORTS.rglob("report.md"))


def test_the_layout_is_quick_and_paper_on_top_then_studies_and_tuning():
    configs = shipped_configs()
    assert [c for c in configs if "/" not in c] == ["paper", "quick"]
    assert all(c.split("/")[0] in ("studies", "tuning") for c in configs if "/" in c)
    assert all(len(c.split("/")) == 3 for c in configs if c.startswith("studies/")), "studies/<group>/<name>.toml"
    assert all(len(c.split("/")) == 2 for c in configs if c.startswith("tuning/")), "tuning/<name>.toml"


@pytest.mark.parametrize("name", shipped_configs())
def test_every_shipped_config_loads(name):
    path = CONFIGS / f"{name}.toml"
    config = load_config(path)
    assert config.sources(), name
    assert tomllib.loads(path.read_text(encoding="utf-8"))  # plain TOML, never evaluated


def test_every_config_has_its_report_and_every_report_its_config():
    configs, reports = set(shipped_configs()), set(report_folders())
    lacking = sorted(c for c in configs - reports if c not in PENDING)
    assert lacking == [], f"configs without a report at reports/<path>/: {lacking}"
    orphans = sorted(r for r in reports - configs if r not in SUMMARIES)
    assert orphans == [], f"reports without a config at benchmark/configs/<path>.toml: {orphans}"
    for name in sorted(configs & reports):
        assert (REPORTS / name / "results.csv").is_file(), f"reports/{name}: no results.csv"


def test_a_pending_config_has_no_report_and_every_exception_is_real():
    configs, reports = set(shipped_configs()), set(report_folders())
    assert set(PENDING) <= configs, "a pending config that is not shipped"
    ran = sorted(set(PENDING) & reports)
    assert ran == [], f"pending configs that now have a report (take them off PENDING): {ran}"
    assert set(SUMMARIES) <= reports and not set(SUMMARIES) & configs
    for folder, command in SUMMARIES.items():
        assert command in (REPORTS / folder / "report.md").read_text(encoding="utf-8")


def test_the_package_data_ships_every_config_and_nothing_else():
    """Every shipped config matches the configs package's globs in pyproject.toml (so the wheel
    carries the subfolders too); the globs take no other kind of file."""
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["package-data"]
    globs = data["gslbench.benchmark.configs"]
    assert all(g.endswith(".toml") for g in globs)
    every = {p.relative_to(CONFIGS) for p in CONFIGS.rglob("*") if p.is_file() and p.suffix != ".py" and "__pycache__" not in p.parts}
    matched = {p.relative_to(CONFIGS) for g in globs for p in CONFIGS.glob(g)}
    assert every == matched, f"configs the wheel would not ship: {sorted(map(str, every - matched))}"


@pytest.mark.slow
def test_the_built_wheel_carries_every_config(tmp_path):
    import subprocess
    import sys

    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path), str(ROOT)],
                   check=True, capture_output=True)
    (wheel,) = tmp_path.glob("gslbench-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {f"gslbench/benchmark/configs/{c}.toml" for c in shipped_configs()}
    assert expected <= names, sorted(expected - names)
    assert not [n for n in names if n.startswith("gslbench/benchmark/configs/") and not n.endswith((".toml", ".py"))]


def test_report_sections_are_chosen_by_name(tmp_path, capsys):
    """``[report] sections = [...]`` picks registered sections in its order; an unknown name is
    refused in one line before anything runs."""
    from report_fixture import build_fixture, fixture_config

    from gslbench.benchmark.cli.main import main
    from gslbench.benchmark.report.writer import REGISTRY, write_report

    config = fixture_config()
    config["report"] = {"sections": ["robustness", "summary"]}
    out = tmp_path / "chosen"
    build_fixture(out, config=config)
    text = write_report(out).read_text(encoding="utf-8")
    headings = [line for line in text.splitlines() if line.startswith("## ")]
    assert headings[0] == "## Robustness" and headings[1] == "## Summary" and len(headings) == 2
    assert {"summary", "robustness", "scale", "paper_vs_measured"} <= set(REGISTRY)
    bad = tmp_path / "bad.toml"
    bad.write_text('[dataset]\nrooms = "builtin"\n[[method]]\nname = "rfnn"\n[report]\nsections = ["summary", "nope"]\n')
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'nope' is not a report section" in err and not (tmp_path / "out").exists()
