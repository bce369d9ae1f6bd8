"""Every figure of the README's Results table is in a committed report's results.csv.

The README's table is parsed, and each figure (accuracy mean ± 95 % CI over seeds, connections,
preprocessing ms per set, training s) is recomputed with pandas from the committed
``reports/<name>/results.csv`` (condition ``test``, status ``ok``) and compared at the printed
precision. A failure names the README row and column, the printed figure and the recomputed one,
so that updating the README after regenerating the reports is quick.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pandas as pd
import pytest
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

#: README row label (its start) -> (report folder, method, the variants' params in row order)
ROWS = {
    "RFNN 1 / 2 / 3 / 4 features": ("paper", "rfnn", [{"features": k} for k in (1, 2, 3, 4)]),
    "Kohonen, gross shift only": ("paper", "kohonen", [{"fine_shift": False, "prune_dormant": False}]),
    "Kohonen + fine shifting + pruning": ("paper", "kohonen", [{"fine_shift": True, "prune_dormant": True}]),
    "MLP (841-100-10)": ("paper", "mlp", [{}]),
    "CNN (LeNet-1-like)": ("paper", "cnn", [{}]),
    "scancontext": ("paper", "scancontext", [{}]),
    "**driftmatch**": ("studies/drift/drift", "driftmatch", [{}]),
    # the "with the floor plan" table: mcl and, on the same test sets, the methods without it
    "mcl, 2,000 particles": ("studies/floor_plan/rooms", "mcl", [{"particles": 2000}]),
    "mcl, 20,000 particles": ("studies/floor_plan/rooms", "mcl", [{"particles": 20000}]),
    "mcl, 50,000 particles": ("studies/floor_plan/rooms", "mcl", [{"particles": 50000}]),
    "mcl kidnapped, 50,000 particles": ("studies/floor_plan/rooms", "mcl", [{"particles": 50000, "initial_heading": "uniform"}]),
    "beside it: driftmatch": ("studies/floor_plan/rooms", "driftmatch", [{}]),
    "beside it: scancontext": ("studies/floor_plan/rooms", "scancontext", [{}]),
}
#: the line that opens the Results section's second table
FLOOR_PLAN_TABLE = "**With the floor plan**"
NUMBER = r"-?\d[\d,]*(?:\.\d+)?"


def _table_after(lines: list[str]) -> list[dict[str, str]]:
    """The rows of the first markdown table in ``lines``, as {header: cell}."""
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    lines = lines[start:end]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    return [dict(zip(header, (c.strip() for c in line.strip("|").split("|")))) for line in lines[2:]]


def results_table() -> list[dict[str, str]]:
    """The rows of the README's first table under ``## Results`` and of its "with the floor plan"
    table, as {header: cell}."""
    section = README.read_text(encoding="utf-8").split("## Results", 1)[1].split("\n## ", 1)[0]
    rows = _table_after(section.splitlines())
    if FLOOR_PLAN_TABLE in section:
        rows += _table_after(section.split(FLOOR_PLAN_TABLE, 1)[1].splitlines())
    return rows


def rows_of(report: str, method: str, params: dict) -> pd.DataFrame:
    r = pd.read_csv(ROOT / "reports" / report / "results.csv")
    r = r[(r["condition"] == "test") & (r["status"] == "ok") & (r["method"] == method)]
    return r[r["params"].map(json.loads) == params]


def mean_ci(values: pd.Series) -> tuple[float, float]:
    x = values.to_numpy(dtype=float)
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def printed(value: float, like: str) -> str:
    """``value`` printed as the README prints ``like`` (same decimals, thousands separators)."""
    decimals = len(like.split(".")[1]) if "." in like else 0
    return f"{value:,.{decimals}f}" if "," in like or value >= 1000 else f"{value:.{decimals}f}"


def check_row(label: str, row: dict[str, str]) -> list[str]:
    """Each disagreement of one README row with its recomputed figures, as a readable line."""
    report, method, variants = next(v for k, v in ROWS.items() if label.startswith(k))
    frames = [rows_of(report, method, p) for p in variants]
    where = f"README Results, row {label!r}"
    if any(f.empty for f in frames):
        return [f"{where}: reports/{report}/results.csv has no ok test rows of {method} {variants}"]
    problems = []
    if all(len(f) == 1 for f in frames):  # one seed: the accuracy alone, no CI over seeds
        accuracies = [(value, None) for value in re.findall(rf"({NUMBER}) %", row["measured"])]
    else:
        accuracies = re.findall(rf"({NUMBER}) ± ({NUMBER})", row["measured"])
    if len(accuracies) != len(frames):
        problems.append(f"{where}, column 'measured': {len(accuracies)} figures for {len(frames)} variants")
    for (mean_txt, ci_txt), frame, p in zip(accuracies, frames, variants):
        if ci_txt is None:
            got = printed(100.0 * float(frame["accuracy"].iloc[0]), mean_txt)
            if got != mean_txt:
                problems.append(f"{where}, column 'measured', {method} {p}: README says {mean_txt} %, "
                                f"reports/{report}/results.csv gives {got} % (one seed)")
            continue
        mean, ci = mean_ci(100.0 * frame["accuracy"])
        if (printed(mean, mean_txt), printed(ci, ci_txt)) != (mean_txt, ci_txt):
            problems.append(f"{where}, column 'measured', {method} {p}: README says {mean_txt} ± {ci_txt} %, "
                            f"reports/{report}/results.csv gives {printed(mean, mean_txt)} ± {printed(ci, ci_txt)} %")
    sizes = re.findall(NUMBER, row.get("connections", ""))
    if sizes:
        counts = pd.concat(frames)["connections"].dropna()
        want = sorted({printed(counts.min(), sizes[0]), printed(counts.max(), sizes[-1])})
        if sorted(set(sizes)) != want:
            problems.append(f"{where}, column 'connections': README says {row['connections']}, recomputed "
                            f"{' – '.join(want)}")
    for column, field in (("prep. ms/set", "prepare_ms_per_set"), ("train s", "train_s"), ("predict ms/set", None)):
        figure = re.findall(NUMBER, row.get(column, ""))
        if figure:
            both = pd.concat(frames)
            per_set = both[field] if field else 1000.0 * both["predict_s"] / both["n_test"]
            value = per_set.mean()  # mean over seeds (and the row's variants)
            if printed(value, figure[0]) != figure[0]:
                problems.append(f"{where}, column {column!r}: README says {figure[0]}, reports/{report}/results.csv "
                                f"gives {printed(value, figure[0])} (mean over seeds{' and variants' if len(frames) > 1 else ''})")
    return problems


def test_the_results_table_has_every_row_it_should():
    labels = [r["method"] for r in results_table()]
    assert len(labels) == len(ROWS)
    for label in labels:
        assert any(label.startswith(k) for k in ROWS), f"README Results row {label!r}: add it to ROWS with its report"


def test_every_results_table_figure_is_in_a_committed_report():
    problems = [p for row in results_table() for p in check_row(row["method"], row)]
    assert not problems, "README figures that no committed results.csv holds:\n" + "\n".join(problems)


def test_the_check_catches_a_wrong_figure():
    row = next(r for r in results_table() if r["method"].startswith("MLP"))
    wrong = dict(row, measured="12.34 ± 5.67 %")
    assert any("README says 12.34 ± 5.67 %" in p for p in check_row(row["method"], wrong))


@pytest.mark.parametrize("figure,value,expected", [(83.666, "83.67", "83.67"), (1280.0, "1,280", "1,280"),
                                                   (0.164, "0.16", "0.16")])
def test_printed_matches_the_readmes_precision(figure, value, expected):
    assert printed(figure, value) == expected


CORRUPTION_SUMMARY = ROOT / "reports" / "studies" / "corruption_model" / "README.md"
#: the summary's columns -> the condition of the rows they come from
CORRUPTION_COLUMNS = {"tested at the training corruption": "robustness:training_corruption=1",
                      "tested at figure 4d's level": "test"}


def corruption_rows() -> list[dict[str, str]]:
    lines = [line for line in CORRUPTION_SUMMARY.read_text(encoding="utf-8").splitlines() if line.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    return [dict(zip(header, (c.strip() for c in line.strip("|").split("|")))) for line in lines[2:]]


def test_every_corruption_model_figure_is_in_its_results_csv():
    problems, seen = [], set()
    for row in corruption_rows():
        reading, variant = row["reading"].strip("`"), row["variant"]
        r = pd.read_csv(ROOT / "reports" / "studies" / "corruption_model" / reading / "results.csv")
        r = r[(r["status"] == "ok") & (r["variant"] == variant)]
        for column, condition in CORRUPTION_COLUMNS.items():
            (mean_txt, ci_txt), = re.findall(rf"({NUMBER}) ± ({NUMBER})", row[column])
            mean, ci = mean_ci(100.0 * r.loc[r["condition"] == condition, "accuracy"])
            if (printed(mean, mean_txt), printed(ci, ci_txt)) != (mean_txt, ci_txt):
                problems.append(f"reports/studies/corruption_model/README.md, {reading} {variant}, column {column!r}: says "
                                f"{mean_txt} ± {ci_txt}, reports/studies/corruption_model/{reading}/results.csv gives "
                                f"{printed(mean, mean_txt)} ± {printed(ci, ci_txt)}")
        seen.add(reading)
    assert seen == {"accumulate", "per_leg", "per_run"}
    assert not problems, "\n".join(problems)


#: the line that opens the Results section's real-buildings table, and its columns -> (doors, condition)
BUILDINGS_TABLE = "**On ten real buildings**"
BUILDINGS_COLUMNS = {
    "doors closed": ("closed", "test"), "doors closed + furniture": ("closed", "robustness:furniture_drawn=1"),
    "doors open": ("open", "test"), "doors open + furniture": ("open", "robustness:furniture_drawn=1"),
}


def test_every_real_buildings_figure_is_the_mean_over_buildings_in_the_committed_csv():
    section = README.read_text(encoding="utf-8").split("## Results", 1)[1].split("\n## ", 1)[0]
    assert BUILDINGS_TABLE in section, "README Results: the real-buildings table is missing"
    rows = _table_after(section.split(BUILDINGS_TABLE, 1)[1].splitlines())
    results = pd.read_csv(ROOT / "reports" / "studies" / "buildings" / "full" / "results.csv")
    results = results[results["status"] == "ok"]
    assert {r["method"] for r in rows} == set(results["method"]), "every method of reports/studies/buildings/full has a row"
    for row in rows:
        for column, (doors, condition) in BUILDINGS_COLUMNS.items():
            g = results[(results["method"] == row["method"]) & (results["doors"] == doors) & (results["condition"] == condition)]
            assert g["building"].nunique() == 10, (row["method"], column)
            expected = 100.0 * g.groupby("building")["accuracy"].mean().mean()  # each building's mean over its seeds, then over buildings
            assert abs(float(row[column]) - expected) <= 0.005 + 1e-9, (row["method"], column, row[column], expected)
