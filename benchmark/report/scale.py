"""The report's scale section (issue 15): accuracy and cost vs the number of classes N.

Shown with ``[report] scale = true``. N is the number of classes a model was trained on (the
length of a row's ``rooms``), so the section reads any source whose datasets differ in size
(the pooled source's ``n_rooms``). Per method (its variants kept apart), from the main-result
rows (condition ``test``, status ok):

* accuracy vs N: mean ± 95 % CI over seeds, or with one seed the Wilson interval over the test
  sets; the N at which the accuracy first falls below 90 % (and, between the two measured N
  around the crossing, the N where the straight line in log N crosses 90 %). A cell whose model
  did not train (:mod:`gslbench.benchmark.report.training_failure`: accuracy within 5 points of
  chance) is shown as a training failure, left out of the accuracies, the curve and the crossing,
  and marked with an x in the figure;
* cost vs N on log-log axes, each with its fitted exponent b of cost ≈ a · N^b (the
  least-squares slope of log cost against log N over every row): fit time (``train_s``),
  per-set predict time with preprocessing (``prepare_ms_per_set`` + 1000 · ``predict_s`` /
  ``n_test``), model size (``model_bytes``) and peak memory of the process that ran the cell
  (``peak_rss_mb``);
* peak memory per worker process at the largest N.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from gslbench.benchmark.report import data as rd

from gslbench.benchmark.report.context import ReportContext
from gslbench.benchmark.report.figures import _figure, _save, _styled
from gslbench.benchmark.report.training_failure import NEAR_CHANCE_POINTS, failure_text, marked_failures

#: the accuracy whose crossing the section reports
THRESHOLD = 0.90
#: the memory target per worker at the largest N (MiB)
WORKER_TARGET_MB = 4096.0
#: cost columns: (column of :func:`scale_rows`, label, unit)
COSTS = (("fit_s", "fit time", "s"), ("predict_ms", "predict time per set (preprocessing included)", "ms"),
         ("model_mb", "model size", "MB"), ("peak_mb", "peak memory of the worker process", "MiB"))


def scale_rows(ctx: ReportContext) -> pd.DataFrame:
    """The main-result rows with N, the cost columns of :data:`COSTS` and ``training_failure``
    (the rows :func:`~gslbench.benchmark.report.training_failure.mark_training_failures` marked)."""
    failed = marked_failures(ctx.data.results)
    t = pd.concat([ctx.data.ok_test.assign(training_failure=False), failed.assign(training_failure=True)])
    t["n"] = [len(json.loads(r)) if isinstance(r, str) else np.nan for r in t["rooms"]]
    t["fit_s"] = t["train_s"].astype(float)
    n_test = t["n_test"].astype(float).where(t["n_test"].astype(float) > 0)
    t["predict_ms"] = t["prepare_ms_per_set"].astype(float).fillna(0.0) + 1000.0 * t["predict_s"].astype(float) / n_test
    t["model_mb"] = t["model_bytes"].astype(float) / 1e6
    t["peak_mb"] = t["peak_rss_mb"].astype(float)
    return t.dropna(subset=["n"])


def exponent(n: pd.Series, cost: pd.Series) -> float:
    """The least-squares slope of log cost against log N (NaN with under two distinct N or a cost <= 0)."""
    ok = (cost > 0) & np.isfinite(cost)
    x, y = np.log(n[ok].astype(float)), np.log(cost[ok].astype(float))
    if x.nunique() < 2:
        return math.nan
    return float(np.polyfit(x, y, 1)[0])


def accuracy_text(g: pd.DataFrame) -> str:
    """``mean ± CI`` over seeds, or ``acc [low–high]`` (Wilson) with one seed."""
    if g["seed"].nunique() > 1:
        m, h = rd.mean_ci(g["accuracy"] * 100)
        return f"{m:.1f} ± {h:.1f}"
    n = int(g["n_test"].sum())
    correct = float((g["accuracy"] * g["n_test"]).sum())
    lo, hi = rd.wilson(correct, n)
    return f"{100 * correct / n:.1f} [{lo * 100:.0f}–{hi * 100:.0f}]"


def crossing(curve: pd.Series) -> str:
    """Where an accuracy-vs-N curve (index N, ascending) first falls below :data:`THRESHOLD`."""
    below = curve[curve < THRESHOLD]
    if below.empty:
        return f"not below 90 % up to N = {int(curve.index.max())}"
    first = int(below.index[0])
    before = curve[curve.index < first]
    if before.empty:
        return f"below 90 % already at N = {first}"
    n0, a0, a1 = int(before.index[-1]), float(before.iloc[-1]), float(below.iloc[0])
    at = math.exp(math.log(n0) + (a0 - THRESHOLD) / (a0 - a1) * (math.log(first) - math.log(n0)))
    return f"N = {first} (between {n0} and {first}; ≈ {at:.0f} by interpolation in log N)"


def _groups(rows: pd.DataFrame, ctx: ReportContext) -> list[tuple[str, pd.DataFrame]]:
    order = {m: i for i, m in enumerate(ctx.data.method_order())}
    keys = sorted(rows.groupby(["method", "variant"]).groups, key=lambda k: (order.get(k[0], len(order)), k[1]))
    return [(variant, rows[(rows["method"] == method) & (rows["variant"] == variant)]) for method, variant in keys]


def _accuracy_cell(g: pd.DataFrame, n: int) -> str:
    """One table cell: the accuracy at N = n, or the training failure its cells were."""
    at = g[g["n"] == n]
    if at.empty:
        return "–"
    failed, trained = at[at["training_failure"]], at[~at["training_failure"]]
    if trained.empty:
        return failure_text(float(failed["accuracy"].mean()), n)
    note = f" ({len(failed)} of {len(at)} seeds: training failure)" if len(failed) else ""
    return accuracy_text(trained) + note


def _curve(g: pd.DataFrame) -> pd.Series:
    """Mean accuracy per N over the cells that trained (index N, ascending)."""
    return g[~g["training_failure"]].groupby("n")["accuracy"].mean().sort_index()


def _accuracy_table(groups: list[tuple[str, pd.DataFrame]], ns: list[int]) -> str:
    records = []
    for variant, g in groups:
        curve = _curve(g)
        records.append([variant, *[_accuracy_cell(g, n) for n in ns],
                        crossing(curve) if len(curve) else "every cell failed to train"])
    table = pd.DataFrame(records, columns=["Variant", *[f"N = {n}" for n in ns], "Falls below 90 % at"])
    return table.to_markdown(index=False)


def _cost_table(groups: list[tuple[str, pd.DataFrame]], ns: list[int]) -> str:
    records = []
    for variant, g in groups:
        for column, label, unit in COSTS:
            means = g.groupby("n")[column].mean()
            records.append([variant, f"{label} ({unit})", *[f"{means[n]:.3g}" if n in means and np.isfinite(means[n]) else "–"
                                                            for n in ns], f"{exponent(g['n'], g[column]):.2f}"])
    table = pd.DataFrame(records, columns=["Variant", "Cost", *[f"N = {n}" for n in ns], "Exponent b"])
    return table.to_markdown(index=False)


@_styled
def scale_figure(path: Path, groups: list[tuple[str, pd.DataFrame]], colors: dict[str, str]) -> None:
    """Accuracy vs N (log x) and the four costs vs N (log-log), one line per variant."""
    fig = _figure(12, 7)
    axes = fig.subplots(2, 3).ravel()
    for variant, g in groups:
        color = colors.get(g["method"].iloc[0])
        acc = _curve(g) * 100
        axes[0].plot(acc.index, acc.values, marker="o", color=color, label=variant)
        failed = g[g["training_failure"]]
        if len(failed):
            axes[0].scatter(failed["n"], failed["accuracy"] * 100, marker="x", s=60, color=color,
                            label=f"{variant}: training failure")
        for ax, (column, _label, _unit) in zip(axes[1:], COSTS):
            means = g.groupby("n")[column].mean()
            means = means[means > 0]
            if len(means):
                ax.plot(means.index, means.values, marker="o", color=color,
                        label=f"{variant} (b = {exponent(g['n'], g[column]):.2f})")
    axes[0].axhline(THRESHOLD * 100, color="grey", linestyle=":", linewidth=1)
    axes[0].set(xscale="log", xlabel="N (rooms)", ylabel="accuracy %", title="accuracy on the test sets")
    axes[0].legend(fontsize=7)
    for ax, (_column, label, unit) in zip(axes[1:], COSTS):
        ax.set(xscale="log", yscale="log", xlabel="N (rooms)", ylabel=unit, title=label)
        ax.legend(fontsize=6)
    axes[-1].set_visible(False)
    _save(fig, path)


def _worker_memory(rows: pd.DataFrame) -> str:
    top = rows[rows["n"] == rows["n"].max()].dropna(subset=["peak_mb"])
    if top.empty:
        return "Peak memory per worker: not recorded (results written before the `peak_rss_mb` column)."
    per_worker = top.groupby(top["worker"].fillna("unknown"))["peak_mb"].max().sort_values(ascending=False)
    verdict = "under" if per_worker.max() < WORKER_TARGET_MB else "over"
    items = "; ".join(f"`{w}` {mb:,.0f} MiB" for w, mb in per_worker.items())
    worst = top.loc[top["peak_mb"].idxmax()]
    return (f"**Peak memory per worker process at N = {int(rows['n'].max())}**: {items}; the largest, "
            f"{per_worker.max():,.0f} MiB ({worst['variant']}), is {verdict} the 4 GB (4,096 MiB) target. Each value "
            "is the resident high-water mark of the process during one cell (Linux: reset at the cell's start), "
            "its baseline included (interpreter, libraries, the datasets it holds).")


def scale(ctx: ReportContext) -> str | None:
    """The section (module docstring); ``None`` without main-result rows."""
    rows = scale_rows(ctx)
    if rows.empty:
        return None
    ns = sorted(int(n) for n in rows["n"].unique())
    groups = _groups(rows, ctx)
    figure = ctx.figure("scale.png", "Accuracy on the test sets vs the number of rooms N (log axis; dotted: 90 %), and "
                        "each cost vs N on log-log axes, one line per variant, means over seeds; b is the fitted "
                        "exponent of cost ≈ a · N^b (least squares in log-log over every row).",
                        lambda path: scale_figure(path, groups, ctx.colors))
    seeds = rows["seed"].nunique()
    interval = ("mean ± 95 % CI over seeds" if seeds > 1 else
                "one seed: accuracy [Wilson 95 % interval over the test sets]")
    n_failed = int(rows["training_failure"].sum())
    failures = (f" {n_failed} cell(s) did not train: a **training failure** is a cell whose test accuracy is less than "
                f"{NEAR_CHANCE_POINTS:g} points above chance (1 / N; `benchmark/report/training_failure.py`); it is shown "
                "as such, never as an accuracy, and is left out of the curve and the crossing (an x in the figure)."
                if n_failed else "")
    return "\n\n".join([
        "## Scale",
        f"Accuracy % vs the number of rooms N trained on ({interval}); the last column is the first measured N at "
        "which the mean accuracy is below 90 %." + failures,
        _accuracy_table(groups, ns),
        figure,
        "Cost vs N, means over seeds, and the fitted exponent b of cost ≈ a · N^b (least-squares slope in log-log "
        "over every row). Fit time is `fit` alone; predict time per set adds the test sets' preprocessing "
        "(`prepare` and `prepare_fitted`) to `predict`; model size is the fitted estimator pickled; timings "
        "come from the shared machine that made the run and are noisy.",
        _cost_table(groups, ns),
        _worker_memory(rows),
    ])
