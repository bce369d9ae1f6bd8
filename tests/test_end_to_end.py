"""The one slower end-to-end test: the shipped paper.toml, at reduced size, through `gslbench run`."""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

PAPER = Path(__file__).resolve().parents[1] / "benchmark" / "configs" / "paper.toml"

#: (text in paper.toml, its replacement): fewer sets, one seed, short training; all else as shipped
REDUCTIONS = [
    ("train_per_room = 16", "train_per_room = 3"),
    ("test_per_room = 18", "test_per_room = 2"),
    ("seeds = [0, 1, 2, 3, 4]", "seeds = [0]"),
    ("params = {features = [1, 2, 3, 4]}", "params = {features = [1, 2, 3, 4], max_epochs = 30}"),
    ("params = {fine_shift = [false, true], prune_dormant = [false, true]}",
     "params = {fine_shift = [false, true], prune_dormant = [false, true], iterations = 300, shift_step_m = 0.25}"),
    ('name = "mlp"\n', 'name = "mlp"\nparams = {max_iter = 60}\n'),
    ('name = "cnn"\n', 'name = "cnn"\nparams = {epochs = 4}\n'),
]


@pytest.mark.slow
def test_reduced_paper_run(tmp_path):
    text = PAPER.read_text()
    for old, new in REDUCTIONS:
        assert text.count(old) == 1, f"paper.toml no longer holds {old!r}; update this test"
        text = text.replace(old, new)
    config = tmp_path / "paper-reduced.toml"
    config.write_text(text)
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "gslbench.benchmark.cli.main", "run", str(config), "--out", str(out), "--quiet"],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    with (out / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    n_conditions = 1 + 4 + 5 + 4 + 1 + 1  # test, the robustness sweep of paper.toml, training corruption, none=0
    assert len(rows) == 11 * n_conditions  # rfnn x4, kohonen x4, mlp, cnn, scancontext
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows if r["status"] != "ok"]
    test = [r for r in rows if r["condition"] == "test"]
    assert sorted({r["method"] for r in test}) == ["cnn", "kohonen", "mlp", "rfnn", "scancontext"]
    for r in test:
        assert (r["n_train"], r["n_test"]) == ("30", "20")
        assert (r["test_sonar"], r["test_rotation_deg"], r["test_translation"]) == ("0.15", "18.0", "0.1")
        assert len(json.loads(r["y_pred"])) == 20 and len(json.loads(r["rooms"])) == 10
        assert 0.0 <= float(r["accuracy"]) <= 1.0
    best = {m: max(float(r["accuracy"]) for r in test if r["method"] == m) for m in ("rfnn", "kohonen", "mlp", "cnn", "scancontext")}
    assert all(acc >= 0.3 for acc in best.values()), best  # ten rooms: chance is 0.1
    at_training = [r for r in rows if r["condition"] == "robustness:training_corruption=1"]
    assert len(at_training) == 11 and {(r["test_sonar"], r["test_rotation_deg"]) for r in at_training} == {("0.05", "9.0")}
    clean = [float(r["accuracy"]) for r in rows if r["condition"] == "robustness:none=0"]
    assert sum(clean) / len(clean) >= 0.3
    report = out / "report.md"
    text = report.read_text(encoding="utf-8")
    for heading in ("## Headline", "## Summary", "## Paper vs measured", "## Robustness", "## Run facts"):
        assert heading in text, heading
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert figures and all((out / f).is_file() for f in figures), figures
