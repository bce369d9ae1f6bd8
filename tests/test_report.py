"""The report writer on a small fixture database (tests/report_fixture.py)."""

from __future__ import annotations

import html
import json
import math
import re
import sqlite3
import sys
from pathlib import Path

import pandas as pd
import pytest
from PIL import Image
from scipy import stats

from gslbench.benchmark.cli.main import main
from gslbench.benchmark.report.writer import write_report
from report_fixture import SWEEP, build_fixture, fixture_config

SECTION_TITLES = [
    "Headline", "Summary", "Paper vs measured", "Figure 12 equivalent: misclassification vs RFNN features",
    "Robustness", "Cost vs accuracy", "Confusion matrices", "Accuracy per room", "Room characters", "Missing / failed", "Run facts",
]


#: the runner's config_json shape: a title and description, methods with ``label``, robustness may be null
RUNNER_SHAPED_CONFIG = fixture_config() | {"title": "Paper replication", "description": "The paper's protocol.",
                                           "robustness": None}
RUNNER_SHAPED_CONFIG["method"] = [m | {"label": None} for m in RUNNER_SHAPED_CONFIG["method"]]


@pytest.fixture(scope="module")
def clean_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A fixture results directory and its report text (written once for the module)."""
    out = tmp_path_factory.mktemp("clean") / "results"
    build_fixture(out)
    return out, write_report(out).read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def problem_report(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The report of a database with a failed cell, skipped cells and a configured method without rows."""
    out = tmp_path_factory.mktemp("problems") / "results"
    build_fixture(out, problems=True, config=RUNNER_SHAPED_CONFIG)
    return write_report(out).read_text(encoding="utf-8")


def section(text: str, title: str) -> str:
    """The body of one ``## title`` section."""
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", text, flags=re.M | re.S)
    assert match, f"no section {title!r}"
    return match.group(1)


def table_rows(body: str) -> list[dict[str, str]]:
    """The first markdown table of a section body, as dicts keyed by header (cells as a reader
    sees them: HTML entities such as ``&lt;`` unescaped)."""
    lines: list[str] = []
    for line in body.splitlines():
        if line.startswith("|"):
            lines.append(line)
        elif lines:
            break
    cells = [[html.unescape(c.strip()) for c in line.strip("|").split("|")] for line in lines]
    header, rows = cells[0], cells[2:]
    return [dict(zip(header, row)) for row in rows]


def close_to_printed(printed: str, expected: float) -> bool:
    """``printed`` is ``expected`` rounded to the digits it shows (thousands separators allowed)."""
    text = printed.replace(",", "")
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(float(text) - expected) <= 0.5 * 10.0 ** -decimals + 1e-9


def test_report_has_every_section_and_valid_png_figures(clean_report: tuple[Path, str]) -> None:
    out, text = clean_report
    headings = re.findall(r"^## (.+)$", text, flags=re.M)
    assert headings == SECTION_TITLES
    images = re.findall(r"!\[([^\]]+)\]\(([^)]+)\)", text)
    assert len(images) >= 4
    for number, (caption, link) in enumerate(images, 1):
        path = out / link
        assert path.parent == out / "figures"
        with path.open("rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
        with Image.open(path) as im:
            im.verify()
        assert f"*Figure {number}. {caption}*" in text  # every figure carries a numbered caption


def test_summary_table_equals_independent_pandas_computation_from_csv(clean_report: tuple[Path, str]) -> None:
    out, text = clean_report
    con = sqlite3.connect(out / "results.sqlite")
    pd.read_sql("SELECT * FROM results", con).to_csv(out / "results.csv", index=False)  # as the store exports it
    con.close()
    csv = pd.read_csv(out / "results.csv")
    main_rows = csv[(csv["condition"] == "test") & (csv["status"] == "ok")]
    rows = {r["Variant"]: r for r in table_rows(section(text, "Summary"))}
    assert len(rows) == main_rows.groupby(["method", "params"]).ngroups == 8
    for variant, g in main_rows.groupby("variant"):
        row = rows[variant]
        acc = 100 * g["accuracy"].to_numpy()
        n = len(acc)
        cell = row["Accuracy % (95 % interval)"]
        assert int(row["Seeds"]) == n
        if n == 1:  # one result: its Wilson interval over the test sets, "acc [low–high]"
            mean_text, bounds = cell.split(" [")
            low, high = (float(x) for x in bounds.rstrip("]").split("–"))
            k, sets = round(g["accuracy"].iloc[0] * g["n_test"].iloc[0]), int(g["n_test"].iloc[0])
            ci = stats.binomtest(k, sets).proportion_ci(method="wilson")
            assert close_to_printed(f"{low:.2f}", 100 * ci.low) and close_to_printed(f"{high:.2f}", 100 * ci.high)
        else:
            mean_text, ci_text = cell.split(" ± ")
            half = stats.t.ppf(0.975, df=n - 1) * acc.std(ddof=1) / math.sqrt(n)
            assert close_to_printed(ci_text, half)
        assert close_to_printed(mean_text, acc.mean())
        assert close_to_printed(row["Misclassification %"], 100 - acc.mean())
        lo, hi = int(g["connections"].min()), int(g["connections"].max())
        assert row["Connections"] == (f"{lo:,}" if lo == hi else f"{lo:,}–{hi:,}")
        assert close_to_printed(row["Prep. ms/set (test)"], g["prepare_ms_per_set"].mean())
        assert close_to_printed(row["Prep. ms/set (train)"], g["prepare_train_ms_per_set"].mean())
        assert close_to_printed(row["Training s"], g["train_s"].mean())
        assert close_to_printed(row["Prediction ms/set"], (1000 * g["predict_s"] / g["n_test"]).mean())
        assert close_to_printed(row["Total ms/query"],
                                g["prepare_ms_per_set"].mean() + (1000 * g["predict_s"] / g["n_test"]).mean())


def test_headline_names_the_best_variant_and_paper_gap(clean_report: tuple[Path, str]) -> None:
    out, text = clean_report
    csv = pd.read_sql("SELECT * FROM results WHERE condition = 'test' AND status = 'ok'",
                      sqlite3.connect(out / "results.sqlite"))
    means = csv.groupby("variant")["accuracy"].mean() * 100
    headline = section(text, "Headline")
    assert f"**Best: {means.idxmax()}** — {means.max():.2f} ± " in headline
    rfnn3 = means["rfnn features=3"]
    paper = section(text, "Paper vs measured")
    assert f"−{98.89 - rfnn3:.2f} points" in paper  # stated plainly, with a real minus sign
    assert "25,100" in paper and "133,000" in paper


def test_robustness_names_the_costliest_axis_and_uses_test_rows_on_the_curve(clean_report: tuple[Path, str]) -> None:
    _, text = clean_report
    body = section(text, "Robustness")
    assert "**rotation_deg costs most**" in body  # the fixture's rotation slope costs 9 points at 18 deg, others <= 1.5
    rows = table_rows(body)
    rotation = [r["Test corruption"] for r in rows if r["Axis"] == "rotation_deg"]
    assert rotation == ["0", "18", "36"]  # 18 = the main test level: the "test" rows, the sweep has 0 and 36
    assert [r["Axis"] for r in rows].count("sonar") == len(SWEEP["sonar"]) + 1
    assert any(r["Axis"] == "none (all axes)" for r in rows)


def test_failed_cell_and_missing_method_are_listed(problem_report: str) -> None:
    body = section(problem_report, "Missing / failed")
    assert "**cnn**: named in the run's config but has no row at all" in body
    failed = table_rows(body.split("### Failed cells")[1])
    assert failed == [{"Method": "kohonen", "Variant": "kohonen fine_shift=true prune_dormant=true", "Seeds": "2",
                       "Conditions": "test",
                       "Error": "fit: FloatingPointError: overflow in the neighbourhood update (at kohonen.py:123)"}]
    skipped = table_rows(body.split("### Skipped cells")[1])
    assert [(r["Variant"], r["Seeds"]) for r in skipped] == [("rfnn features=9", "0, 1, 2")]
    assert "use features <= 8" in skipped[0]["Reason"]
    assert "no successful result for cnn, 1 cell failed, 3 cells skipped" in section(problem_report, "Headline")
    summary = {r["Variant"]: r for r in table_rows(section(problem_report, "Summary"))}
    assert summary["kohonen fine_shift=true prune_dormant=true"]["Seeds"] == "2 (1 failed/skipped)"
    assert "cnn" not in summary


def test_clean_database_says_nothing_is_missing(clean_report: tuple[Path, str]) -> None:
    assert "None: every method has results" in section(clean_report[1], "Missing / failed")


def test_run_facts(clean_report: tuple[Path, str]) -> None:
    facts = section(clean_report[1], "Run facts")
    assert "wall time 3,661.0 s (1:01:01)" in facts
    assert "git commit `abc1234`" in facts and "backend loky" in facts
    assert "| torch     | 2.13.0  |" in facts
    assert "Seeds in the config: [0, 1, 2]" in facts


@pytest.mark.slow
def test_report_is_deterministic(clean_report: tuple[Path, str], tmp_path: Path) -> None:
    first, _ = clean_report
    second = tmp_path / first.name  # the same folder name: the report's title
    build_fixture(second)
    write_report(second)
    assert (first / "report.md").read_bytes() == (second / "report.md").read_bytes()
    pngs = sorted(p.name for p in (first / "figures").glob("*.png"))
    assert len(pngs) >= 4 and pngs == sorted(p.name for p in (second / "figures").glob("*.png"))
    for name in pngs:
        assert (first / "figures" / name).read_bytes() == (second / "figures" / name).read_bytes(), name


def test_report_degrades_without_data_or_generator(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Sections without data are left out; without the generator the gallery is a one-line note."""
    monkeypatch.setitem(sys.modules, "gslbench.datasets.simulator.generate", None)  # makes `import gslbench.datasets.simulator.generate` fail
    out = tmp_path / "results"
    db = build_fixture(out)
    with sqlite3.connect(db) as con:  # only the mlp's main rows, without labels
        con.execute("DELETE FROM results WHERE method != 'mlp' OR condition != 'test'")
        con.execute("UPDATE results SET y_true = NULL, y_pred = NULL")
    text = write_report(out).read_text(encoding="utf-8")
    headings = re.findall(r"^## (.+)$", text, flags=re.M)
    for absent in ("Figure 12 equivalent: misclassification vs RFNN features", "Robustness", "Confusion matrices"):
        assert absent not in headings
    assert {"Headline", "Summary", "Paper vs measured", "Missing / failed", "Run facts"} <= set(headings)
    assert "**rfnn**: named in the run's config but has no row at all" in text
    note = section(text, "Room characters").strip()
    assert note.startswith("Not drawn: the dataset generator is not available")
    assert len(note.splitlines()) == 1


def test_report_of_a_run_where_every_cell_failed(tmp_path: Path) -> None:
    out = tmp_path / "results"
    db = build_fixture(out)
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM results WHERE condition != 'test'")
        con.execute("UPDATE results SET status = 'failed', error = 'load method: ImportError: no torch', accuracy = NULL")
    text = write_report(out).read_text(encoding="utf-8")
    assert "- **No successful result** in the database." in section(text, "Headline")
    assert "no successful result for rfnn, kohonen, mlp, cnn, 22 cells failed" in section(text, "Headline")
    assert "- **cnn**: no successful result (3 cells failed)." in section(text, "Missing / failed")
    assert re.findall(r"^## (.+)$", text, flags=re.M) == ["Headline", "Room characters", "Missing / failed", "Run facts"]


def test_gallery_degrades_to_a_note_for_a_missing_rooms_folder(tmp_path: Path) -> None:
    from gslbench.benchmark.report.context import ReportContext
    from gslbench.benchmark.report.data import load_report_data
    from gslbench.benchmark.report.gallery import samples

    config = fixture_config()
    config["dataset"]["rooms"] = str(tmp_path / "no-such-rooms")
    out = tmp_path / "results"
    build_fixture(out, config=config)
    ctx = ReportContext(data=load_report_data(out), figures_dir=out / "figures", figures_link="figures")
    lines = samples(ctx).splitlines()
    assert lines[0] == "## Room characters" and lines[1] == "" and len(lines) == 3
    assert lines[2].startswith("Not drawn: the run's data sets cannot be regenerated") and "no-such-rooms" in lines[2]
    assert not (out / "figures").exists()


def test_gallery_draws_every_room(clean_report: tuple[Path, str]) -> None:
    from gslbench.benchmark.report.data import load_report_data
    from gslbench.datasets.simulator.generate import generate
    from gslbench.datasets.simulator.spec import DatasetSpec

    out, text = clean_report
    assert "(figures/room_characters.png)" in section(text, "Room characters")
    table = {k: v for k, v in fixture_config()["dataset"].items() if k != "seeds"}
    source = load_report_data(out).source_at_first_seed()
    gallery, seed = source.gallery(), source.seed
    rooms, rows = gallery.classes, gallery.rows
    assert seed == fixture_config()["dataset"]["seeds"][0]
    assert [label.split("\n")[0] for label, _ in rows] == ["no corruption", "train", "test"]
    data = generate(DatasetSpec.from_mapping(table).replace(seed=seed, train_per_room=1, test_per_room=1))
    assert rooms == list(data.rooms) and len(rooms) == 10
    for (_, images), split in zip(rows[1:], ("train", "test")):
        assert images.shape == (10, 29, 29)
        for k in range(10):  # room k's image is that room's set of that split
            assert (images[k] == data.images[(data.labels == k) & (data.split == split)][0]).all()
    assert all(images.any(axis=(1, 2)).all() for _, images in rows)  # every character has mapped points


@pytest.mark.slow
def test_cli_report_out_elsewhere_and_missing_database(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "results"
    build_fixture(out)
    report = tmp_path / "docs" / "report.md"
    assert main(["report", str(out), "--out", str(report)]) == 0
    assert capsys.readouterr().out.strip() == str(report)
    links = re.findall(r"!\[[^\]]+\]\(([^)]+)\)", report.read_text(encoding="utf-8"))
    assert links and all(link.startswith("../results/figures/") for link in links)  # relative to the report
    assert all((report.parent / link).is_file() for link in links)
    assert main(["report", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "results.sqlite" in err and "gslbench run" in err


def test_runner_shaped_config_gives_title_and_description(problem_report: str) -> None:
    assert problem_report.startswith("# gslbench report: Paper replication\n\nThe paper's protocol.\n")
    assert "Seeds in the config: [0, 1, 2]" in problem_report


def test_per_room_accuracy_equals_an_independent_count(clean_report: tuple[Path, str]) -> None:
    out, text = clean_report
    rows = {r["room"]: r for r in table_rows(section(text, "Accuracy per room"))}
    con = sqlite3.connect(out / "results.sqlite")
    frame = pd.read_sql("SELECT * FROM results WHERE condition = 'test' AND status = 'ok'", con)
    con.close()
    variants = [h for h in next(iter(rows.values())) if h != "room"]
    assert variants
    for variant in variants:
        g = frame[frame["variant"] == variant]
        for room, row in rows.items():
            per_seed = []
            for rooms, y_true, y_pred in zip(g["rooms"], g["y_true"], g["y_pred"]):
                label = json.loads(rooms).index(room)
                pairs = [(t, p) for t, p in zip(json.loads(y_true), json.loads(y_pred)) if t == label]
                per_seed.append(100.0 * sum(t == p for t, p in pairs) / len(pairs))
            printed = row[variant]
            if " [" in printed:  # too few seeds for a t-interval: the pooled share, Wilson bounds
                share, bounds = printed.split(" [")
                low, high = (float(b) for b in bounds.rstrip("]").split("–"))
                pooled = [(t == p) for rooms, y_true, y_pred in zip(g["rooms"], g["y_true"], g["y_pred"])
                          for t, p in zip(json.loads(y_true), json.loads(y_pred)) if t == json.loads(rooms).index(room)]
                expected = 100.0 * sum(pooled) / len(pooled)
                assert close_to_printed(share, expected), (variant, room)
                assert 0 <= low <= expected + 0.5 and expected - 0.5 <= high <= 100, (variant, room, printed)
            else:
                assert close_to_printed(printed.split(" ± ")[0], sum(per_seed) / len(per_seed)), (variant, room)


@pytest.mark.parametrize("name", ["report.html", "report.pdf", "report"])
def test_report_out_refuses_an_extension_it_does_not_write(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                          name: str) -> None:
    out = tmp_path / "results"
    build_fixture(out)
    assert main(["report", str(out), "--out", str(tmp_path / name)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "writes markdown only; give a path ending in .md" in err
    assert not (tmp_path / name).exists()


@pytest.mark.slow
def test_a_zero_connection_variant_is_named_under_the_size_plot(tmp_path: Path) -> None:
    out = tmp_path / "results"
    build_fixture(out)
    con = sqlite3.connect(out / "results.sqlite")
    with con:
        con.execute("UPDATE results SET connections = 0, free_parameters = 8410 WHERE method = 'mlp'")
    con.close()
    body = section(write_report(out).read_text(encoding="utf-8"), "Cost vs accuracy")
    assert "Not drawn from the size panel (size unknown or 0 connections: no point on a log scale): mlp hidden=32." in body
    assert "Not drawn from the cost panel" not in body  # every fixture variant has a time per query
def test_wording_one_ci_value_and_one_architecture(clean_report: tuple[Path, str]) -> None:
    from gslbench.benchmark.report import data as rd
    from gslbench.benchmark.report.paper import ci_range, paper_comparison

    assert ci_range(1.991, 1.989) == "±1.99" and ci_range(1.5, 2.0) == "±1.50 to ±2.00"
    table = rd.summary(rd.load_report_data(clean_report[0]))
    claims = list(paper_comparison(table)["Claim (paper section)"])
    assert "Best RFNN architecture (§5)" in claims  # four architectures ran: which one is best is a finding
    one = table[(table["method"] != "rfnn") | (table["variant"] == "rfnn features=3")]
    assert "Best RFNN architecture (§5)" not in list(paper_comparison(one)["Claim (paper section)"])  # one ran: nothing to compare


def test_the_main_condition_is_named_as_our_reading_and_set_beside_the_others(clean_report: tuple[Path, str]) -> None:
    _, text = clean_report
    head = section(text, "Headline")
    assert "at test corruption 15 % / 18° / 10 % (figure 4d's level: our reading" in head
    versus = section(text, "Paper vs measured")
    assert "Trained at 5 % / 9° / 5 %, our choice" in versus
    header = next(line for line in versus.splitlines() if line.startswith("| Variant"))
    assert [c.strip() for c in header.strip("|").split("|")] == [
        "Variant", "main test condition (15 % / 18° / 10 %)", "no corruption (0 % / 0° / 0 %)"]


def test_headline_pairs_the_best_with_each_method_on_the_same_sets(clean_report: tuple[Path, str]) -> None:
    """The headline's McNemar line, recomputed independently from the stored labels."""
    out, text = clean_report
    rows = pd.read_sql("SELECT * FROM results WHERE condition = 'test' AND status = 'ok'",
                       sqlite3.connect(out / "results.sqlite"))
    headline = section(text, "Headline")
    line = next(x for x in headline.splitlines() if x.startswith("- **Paired with the best**"))
    best = rows.groupby("variant")["accuracy"].mean().idxmax()
    for part in line.split(": ", 1)[1].rstrip(".").split("; "):
        other = part.removeprefix("vs ").split(":")[0]
        a, b = rows[rows["variant"] == best], rows[rows["variant"] == other]
        only_a = only_b = 0
        for _, ra in a.iterrows():
            rb = b[(b["seed"] == ra["seed"]) & (b["dataset_key"] == ra["dataset_key"])]
            if rb.empty:  # a seed the other variant did not run (the fixture's mlp has one seed)
                continue
            rb = rb.iloc[0]
            t = json.loads(ra["y_true"])
            ok_a = [p == y for p, y in zip(json.loads(ra["y_pred"]), t)]
            ok_b = [p == y for p, y in zip(json.loads(rb["y_pred"]), t)]
            only_a += sum(x and not y for x, y in zip(ok_a, ok_b))
            only_b += sum(y and not x for x, y in zip(ok_a, ok_b))
        if only_a + only_b == 0:
            assert "the same outcome" in part
            continue
        assert f"they differ on {only_a + only_b:,} of" in part and f"right on {only_a:,}, {other} on {only_b:,})" in part
        p = stats.binomtest(only_a, only_a + only_b).pvalue
        assert ("p < 0.001" in part) if p < 0.001 else close_to_printed(part.rsplit("p = ", 1)[1], p)


@pytest.mark.slow
def test_a_report_without_paper_true_speaks_no_paper(tmp_path: Path) -> None:
    """Issue 25: the paper's wording, references and conditions only with ``[report] paper = true``."""
    out = tmp_path / "results"
    build_fixture(out, config=fixture_config() | {"report": {}})
    text = write_report(out).read_text(encoding="utf-8")
    head = section(text, "Headline")
    assert "figure 4d" not in text and "Paper vs measured" not in text and "OCR network" not in text
    assert "at test corruption 15 % / 18° / 10 % (sonar / rotation per turn / translation)" in head
    assert "- **Paired with the best** (exact McNemar test on the same test sets, pooled over 3 seeds" in head


def test_the_run_facts_read_back_are_the_stores(clean_report: tuple[Path, str], tmp_path: Path) -> None:
    """A committed report keeps no store: its run facts, read back from report.md, are the store's runs."""
    from gslbench.benchmark.report.run_record import runs_from_report

    out, text = clean_report
    (tmp_path / "report.md").write_text(text, encoding="utf-8")
    con = sqlite3.connect(out / "results.sqlite")
    stored = pd.read_sql("SELECT * FROM runs ORDER BY started_at, run_id", con)
    con.close()
    back = runs_from_report(tmp_path / "report.md", lambda toml: "{}")
    assert list(back["run_id"]) == list(stored["run_id"])
    for column in ("started_at", "finished_at", "git_commit", "jobs", "backend"):
        assert list(back[column]) == list(stored[column]), column
    assert back["config_toml"].iloc[-1].rstrip() == stored["config_toml"].iloc[-1].rstrip()
    assert json.loads(back["machine"].iloc[-1]) == json.loads(stored["machine"].iloc[-1])
    assert json.loads(back["versions"].iloc[-1]) == json.loads(stored["versions"].iloc[-1])


FIXTURE_TOML = """title = "Rebuilt"
[dataset]
rooms = "builtin"
train_per_room = 16
test_per_room = 18
train_corruption = {sonar = 0.05, rotation_deg = 9.0, translation = 0.05}
test_corruption = {sonar = 0.15, rotation_deg = 18.0, translation = 0.10}
seeds = [0, 1, 2]

[[method]]
name = "rfnn"
params = {features = [1, 2, 3, 4]}

[[method]]
name = "kohonen"
params = {fine_shift = [false, true]}

[[method]]
name = "mlp"
params = {max_iter = 300}

[[method]]
name = "cnn"

[robustness]
sonar = [0.0, 0.1, 0.3]
rotation_deg = [0.0, 36.0]
translation = [0.0, 0.2]

[report]
paper = true
"""


@pytest.mark.slow
def test_a_committed_report_rebuilt_from_results_csv_is_the_same_report(tmp_path: Path) -> None:
    """``gslbench report`` on a folder of results.csv + report.md (no store) writes the store's report."""
    import shutil
    import tomllib

    from gslbench.benchmark.harness.config import parse_config
    from gslbench.benchmark.harness.store import ResultStore

    out = tmp_path / "store"
    config = parse_config(tomllib.loads(FIXTURE_TOML), out / "config.toml", FIXTURE_TOML)
    build_fixture(out, config=json.loads(config.canonical_json()))
    con = sqlite3.connect(out / "results.sqlite")
    con.execute("UPDATE runs SET config_toml = ?", (FIXTURE_TOML,))  # the run's own config text, as the runner stores
    con.commit()
    con.close()
    text = write_report(out).read_text(encoding="utf-8")
    committed = tmp_path / "committed"
    committed.mkdir()
    with ResultStore(out) as store:
        store.export_csv(committed / "results.csv")
    shutil.copy(out / "report.md", committed / "report.md")
    assert write_report(committed).read_text(encoding="utf-8").replace("committed", "store") == text


def test_a_committed_reports_relative_paths_read_against_config_dir(clean_report: tuple[Path, str], tmp_path: Path) -> None:
    """The printed config's relative ``buildings`` folder was relative to the run's config file: the rebuild
    names ``--config-dir`` where it does not resolve against the report folder, and reads it against that folder."""
    from building_maps import two_offices, write_building
    from gslbench.benchmark.harness.store import ResultStore
    from gslbench.benchmark.report.data import load_committed
    from gslbench.datasets.errors import InputError

    out, text = clean_report
    committed = tmp_path / "reports" / "study"
    committed.mkdir(parents=True)
    with ResultStore(out) as store:
        store.export_csv(committed / "results.csv")
    toml = '[dataset]\nsource = "buildings"\nbuildings = "../maps"\n\n[[method]]\nname = "mlp"\n'
    printed_config = re.sub(r"(### Config\n\n```toml\n).*?(\n```)", lambda m: m.group(1) + toml.rstrip() + m.group(2), text,
                            count=1, flags=re.S)
    (committed / "report.md").write_text(printed_config, encoding="utf-8")
    write_building(tmp_path / "maps" / "offices", *two_offices())  # ../maps from tmp_path/configs, not from the report
    (tmp_path / "configs").mkdir()
    with pytest.raises(InputError, match=r"buildings.*--config-dir FOLDER"):
        load_committed(committed)
    data = load_committed(committed, tmp_path / "configs")
    assert data.config["dataset"]["source"] == "buildings" and len(data.results) == len(pd.read_csv(committed / "results.csv"))


def test_a_one_method_study_pairs_its_best_variant_with_the_runner_up(tmp_path: Path) -> None:
    """A tuning study (one method, several variants) has no other method: its headline pairs the best
    variant with the second by accuracy, on the same test sets."""
    out = tmp_path / "one"
    build_fixture(out)
    con = sqlite3.connect(out / "results.sqlite")
    con.execute("DELETE FROM results WHERE method != 'rfnn'")
    con.commit()
    ranked = pd.read_sql("SELECT variant, AVG(accuracy) AS a FROM results WHERE condition = 'test' AND status = 'ok' "
                         "GROUP BY variant ORDER BY a DESC", con)
    con.close()
    head = section(write_report(out).read_text(encoding="utf-8"), "Headline")
    assert "Paired with the best" not in head
    (line,) = [x for x in head.splitlines() if x.startswith("- **Paired with the runner-up variant**")]
    assert f"vs {ranked['variant'].iloc[1]}: they differ on" in line


@pytest.mark.slow  # three whole reports with their figures (about 12 s): the full suite runs it
def test_shortlist_section_shows_only_where_a_list_lost_a_true_room(tmp_path: Path) -> None:
    out = tmp_path / "results"
    db = build_fixture(out)
    text = write_report(out).read_text(encoding="utf-8")
    assert "## Shortlist" not in text  # no method of the fixture has a shortlist
    with sqlite3.connect(db) as con:
        con.execute("UPDATE results SET shortlist_recall = 1.0 WHERE method = 'mlp'")
    assert "## Shortlist" not in write_report(out).read_text(encoding="utf-8")  # every true room was on the lists
    with sqlite3.connect(db) as con:
        seeds = [s for (s,) in con.execute("SELECT DISTINCT seed FROM results WHERE method = 'mlp' ORDER BY seed")]
        con.execute("UPDATE results SET shortlist_recall = 0.9 WHERE method = 'mlp' AND seed = ?", (seeds[-1],))
        cells = con.execute("SELECT COUNT(*) FROM results WHERE method = 'mlp' AND condition = 'test'").fetchone()[0]
    body = section(write_report(out).read_text(encoding="utf-8"), "Shortlist")
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in body.splitlines() if line.startswith("| mlp")]
    main = next(values for values in rows if values[1] == "test")
    assert main[2] == str(cells) and main[4] == "1" and main[6] == f"90.00 (seed {seeds[-1]})"
    assert main[5] == f"{100 * (1 - 0.1 / cells):.2f}"
    assert len(rows) > 1 and all(values[4] == "1" for values in rows)  # every test condition of that seed's cell lost a set
