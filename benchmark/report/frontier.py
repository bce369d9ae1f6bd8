"""Issue 17's summary: the five target rows of the frontier study, from its committed result folders.

``python -m gslbench.benchmark.report.frontier DIR`` reads ``DIR/rooms/results.csv`` (the ten
rooms with the robustness axes), ``DIR/unknown/results.csv`` (the storage room withheld) and
``DIR/buildings/results.csv`` (the real buildings, furniture drawn at test), and writes
``DIR/report.md``: for every target, each variant's accuracy (mean ± 95 % CI over seeds; for the
buildings, each seed's mean over buildings) and its cost per test set, then ``DIR/notes.md``
(what was tried, written by hand) when it exists. A missing folder leaves its rows out.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from sklearn.metrics import roc_auc_score

from gslbench.benchmark.harness.results_reader import read_results

from gslbench.benchmark.report.training_failure import mark_training_failures
from gslbench.benchmark.harness.store import CSV_NAME, DB_NAME
from gslbench.benchmark.report.data import mean_ci
from gslbench.benchmark.report.open_set import OPERATING_ACCEPTANCE, at_acceptance, at_threshold, seed_arrays
from gslbench.datasets.errors import InputError
from gslbench.datasets.safe_io import write_text


@dataclass(frozen=True)
class Target:
    """One row of issue 17's table: a condition of one result folder and the accuracy asked for."""

    name: str
    folder: str
    condition: str
    target_pct: float


#: issue 17's accuracy targets (the unknown room's is a rejection rate, below)
TARGETS = (
    Target("heading noise 36° per turn", "rooms", "robustness:rotation_deg=36", 98.89),
    Target("start heading unknown (0–180°)", "rooms", "robustness:start_heading_error_deg=180", 98.89),
    Target("furniture moved by up to 2 m", "rooms", "robustness:furniture_shift_m=2", 95.0),
    Target("real furniture added (buildings, drawn)", "buildings", "robustness:furniture_drawn=1", 95.0),
)
#: the unknown room: rejected at 95 % acceptance of the known rooms, and AUROC
UNKNOWN_REJECTION_PCT, UNKNOWN_AUROC = 95.0, 0.99


def _load(folder: Path) -> pd.DataFrame | None:
    """The ok rows of a result folder (its results.sqlite, else results.csv), or ``None`` if it has none."""
    if not any((folder / name).is_file() for name in (DB_NAME, CSV_NAME)):
        return None
    frame = mark_training_failures(read_results(folder))
    return frame[frame["status"] == "ok"]


def _cost_ms(rows: pd.DataFrame) -> float:
    """Preprocessing + prediction per test set, ms, mean over rows."""
    return float((rows["prepare_ms_per_set"].fillna(0.0) + 1000.0 * rows["predict_s"] / rows["n_test"]).mean())


def accuracy_rows(results: pd.DataFrame, condition: str) -> pd.DataFrame:
    """Per variant at ``condition``: accuracy % over seeds (a seed's buildings pooled by their mean), cost.

    Returns
    -------
    DataFrame
        Columns ``method, variant, seeds, accuracy_pct, accuracy_ci, cost_ms, train_s``, best first.
    """
    rows = results[results["condition"] == condition]
    out = []
    for (method, variant), g in rows.groupby(["method", "variant"], sort=False):
        per_seed = 100.0 * g.groupby("seed")["accuracy"].mean()
        acc, ci = mean_ci(per_seed.to_numpy())
        out.append({"method": method, "variant": variant, "seeds": len(per_seed), "accuracy_pct": acc,
                    "accuracy_ci": ci, "cost_ms": _cost_ms(g), "train_s": float(g["train_s"].mean())})
    frame = pd.DataFrame(out, columns=["method", "variant", "seeds", "accuracy_pct", "accuracy_ci", "cost_ms", "train_s"])
    return frame.sort_values("accuracy_pct", ascending=False, kind="stable").reset_index(drop=True)


def unknown_rows(results: pd.DataFrame) -> pd.DataFrame:
    """Per variant (main test rows with a withheld room): rejection % at 95 % known acceptance, AUROC, cost."""
    rows = results[(results["condition"] == "test") & results["unknown_rooms"].notna()]
    out = []
    for (method, variant), g in rows.groupby(["method", "variant"], sort=False):
        seeded = [(r, a) for r, a in ((r, seed_arrays(r)) for _, r in g.iterrows()) if a is not None]
        arrays = [a for _, a in seeded]
        if not arrays:
            continue
        rejected = [100.0 * at_acceptance(*a, OPERATING_ACCEPTANCE)["rejected"] for a in arrays]
        auroc = [roc_auc_score(t >= 0, s) for s, t, _ in arrays if (t >= 0).any() and (t < 0).any()]
        rej, rej_ci = mean_ci(rejected)
        # the threshold a robot could use: chosen by cross-validation over the training sets (score_threshold)
        trained = [at_threshold(a[0], a[1], float(r["score_threshold"])) for r, a in seeded
                   if pd.notna(r.get("score_threshold"))]
        out.append({"method": method, "variant": variant, "seeds": len(arrays), "rejected_pct": rej, "rejected_ci": rej_ci,
                    "auroc": float(np.mean(auroc)) if auroc else math.nan,
                    "trained_rejected_pct": 100.0 * (1.0 - float(np.mean([x["false_positive"] for x in trained]))) if trained else math.nan,
                    "trained_accepted_pct": 100.0 * float(np.mean([x["accepted"] for x in trained])) if trained else math.nan,
                    "closed_pct": float(100.0 * g["accuracy"].mean()), "cost_ms": _cost_ms(g),
                    "train_s": float(g["train_s"].mean())})
    frame = pd.DataFrame(out, columns=["method", "variant", "seeds", "rejected_pct", "rejected_ci", "auroc",
                                       "trained_rejected_pct", "trained_accepted_pct", "closed_pct", "cost_ms", "train_s"])
    return frame.sort_values("rejected_pct", ascending=False, kind="stable").reset_index(drop=True)


def _ratio(cost_ms: float, table: pd.DataFrame, baseline: str) -> str:
    """``cost_ms`` over the ``baseline`` variant's (same table), e.g. ``1.8×``; ``—`` without it."""
    base = table[table["variant"] == baseline]["cost_ms"]
    return f"{cost_ms / float(base.iloc[0]):.2f}×" if len(base) and float(base.iloc[0]) > 0 else "—"


def _num(value: float) -> str:
    return "—" if math.isnan(value) else f"{value:.2f}"


def _pm(value: float, ci: float) -> str:
    return f"{value:.2f}" if math.isnan(ci) else f"{value:.2f} ± {ci:.2f}"


def _verdict(best: float, target: float, unit: str = " points", digits: int = 2) -> str:
    return "**met**" if best >= target - 1e-9 else f"**missed by {target - best:.{digits}f}{unit}**"


def target_section(target: Target, table: pd.DataFrame, baseline: str) -> list[str]:
    """One target's markdown: verdict of the best variant, then every variant."""
    best = table.iloc[0]
    lines = [f"### {target.name} (target ≥ {target.target_pct:g} %)", "",
             f"Best: {best['variant']} {best['accuracy_pct']:.2f} %: {_verdict(best['accuracy_pct'], target.target_pct)}.", "",
             "| method | variant | seeds | accuracy % (mean ± 95 % CI) | ms per test set (prep. + predict) | × baseline | train s |",
             "|---|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        lines.append(f"| {r['method']} | {r['variant']} | {r['seeds']} | {_pm(r['accuracy_pct'], r['accuracy_ci'])} "
                     f"| {r['cost_ms']:.3g} | {_ratio(r['cost_ms'], table, baseline)} | {r['train_s']:.3g} |")
    return lines + [""]


def unknown_section(table: pd.DataFrame, baseline: str) -> list[str]:
    """The unknown room's markdown: rejection at 95 % acceptance and AUROC of every variant."""
    best = table.iloc[0]
    lines = [f"### unknown room rejected at 95 % acceptance of the known rooms (target ≥ {UNKNOWN_REJECTION_PCT:g} %, "
             f"AUROC ≥ {UNKNOWN_AUROC:g})", "",
             f"Best: {best['variant']} {best['rejected_pct']:.2f} % rejected "
             f"({_verdict(best['rejected_pct'], UNKNOWN_REJECTION_PCT)}), AUROC {best['auroc']:.3f} "
             f"({_verdict(best['auroc'], UNKNOWN_AUROC, '', 4)}); best AUROC of any variant {table['auroc'].max():.4f}.", "",
             "The threshold of the first columns is read off the test scores (it describes the trade-off); "
             "the robot's own threshold is chosen by cross-validation over the training sets (`score_threshold`): "
             "the columns \"training threshold\" give the unknown sets it rejects and the known sets it accepts.", "",
             "| method | variant | seeds | rejected % (mean ± 95 % CI) | AUROC | training threshold: rejected % "
             "| training threshold: known accepted % | known rooms' accuracy % | ms per test set | × baseline | train s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        lines.append(f"| {r['method']} | {r['variant']} | {r['seeds']} | {_pm(r['rejected_pct'], r['rejected_ci'])} "
                     f"| {r['auroc']:.4f} | {_num(r['trained_rejected_pct'])} | {_num(r['trained_accepted_pct'])} "
                     f"| {r['closed_pct']:.2f} | {r['cost_ms']:.3g} | {_ratio(r['cost_ms'], table, baseline)} "
                     f"| {r['train_s']:.3g} |")
    return lines + [""]


def write_summary(folder: Path, baseline: str) -> Path:
    """Write ``folder/report.md`` from the result folders under ``folder`` (module docstring).

    ``baseline`` is the variant whose cost per test set every row is compared with (the study's
    choice: issue 17 compares with today's per-set time, ``--baseline driftmatch``).
    """
    lines = ["# Frontier, round two (issue 17): the lost robot in a changing building", "",
             f"Generated by `python -m gslbench.benchmark.report.frontier {folder} --baseline {baseline}` from "
             "`rooms/`, `unknown/` and `buildings/` (each a `gslbench run` folder with its own report.md). "
             f"Cost per test set = preprocessing + prediction, ms, mean over seeds, measured on a shared, "
             f"loaded 2-core machine: noisy; × baseline: over `{baseline}`'s in the same run.", "", "## The five targets", ""]
    frames = {name: _load(folder / name) for name in ("rooms", "unknown", "buildings")}
    for target in TARGETS:
        results = frames[target.folder]
        table = None if results is None else accuracy_rows(results, target.condition)
        lines += target_section(target, table, baseline) if table is not None and len(table) else [f"### {target.name}: not run", ""]
    unknown = None if frames["unknown"] is None else unknown_rows(frames["unknown"])
    lines += unknown_section(unknown, baseline) if unknown is not None and len(unknown) else ["### unknown room: not run", ""]
    notes = folder / "notes.md"
    if notes.is_file():
        lines += [notes.read_text(encoding="utf-8").rstrip(), ""]
    return write_text(folder / "report.md", "\n".join(lines), root=folder)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m gslbench.benchmark.report.frontier DIR``."""
    parser = argparse.ArgumentParser(prog="python -m gslbench.benchmark.report.frontier", description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path, help="the frontier study folder (holding rooms/, unknown/, buildings/)")
    parser.add_argument("--baseline", required=True, help="the variant costs are compared with (issue 17: driftmatch)")
    args = parser.parse_args(argv)
    try:
        if not args.folder.is_dir():
            raise InputError(f"{args.folder}: no such folder; give the frontier study folder (e.g. reports/studies/frontier)")
        print(write_summary(args.folder, args.baseline))
    except InputError as err:
        print(f"frontier: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
