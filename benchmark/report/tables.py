"""The report's tables and number formats (GitHub-flavoured markdown via ``DataFrame.to_markdown``)."""

from __future__ import annotations

import json
import math
from typing import Any

import pandas as pd

from gslbench.benchmark.report import paper_figures as paper
from gslbench.benchmark.report.data import ReportData, effective_params

MINUS = "\N{MINUS SIGN}"


def markdown(frame: pd.DataFrame) -> str:
    """A frame as a GitHub-flavoured markdown table (text cells, left-aligned, no index)."""
    return frame.astype(str).to_markdown(index=False, disable_numparse=True)


def cell_text(text: Any) -> str:
    """Text safe inside one markdown table cell (one line, pipes escaped)."""
    return " ".join(str(text).split()).replace("|", "\\|")


def num(x: float) -> str:
    """A measured time or size at a precision that suits its magnitude ("n/a" when missing)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    a = abs(x)
    if a >= 100:
        return f"{x:,.0f}"
    if a >= 10:
        return f"{x:.1f}"
    if a >= 1 or a == 0:
        return f"{x:.2f}"
    return f"{x:.{2 - math.floor(math.log10(a))}f}"  # three significant digits, never exponent notation


def pct(mean: float, ci: float) -> str:
    """An accuracy in percent with its 95 % CI half-width, e.g. "98.89 ± 0.50" ("± n/a": one seed)."""
    return f"{mean:.2f} ± {'n/a' if math.isnan(ci) else f'{ci:.2f}'}"


def signed(x: float, digits: int = 2) -> str:
    """A difference with an explicit sign (a real minus sign)."""
    return f"{'+' if x >= 0 else MINUS}{abs(x):,.{digits}f}"


def count(lo: float, hi: float) -> str:
    """A connection / parameter count over seeds: one value, a range, or "unknown"."""
    if lo is None or pd.isna(lo):
        return "unknown"
    return f"{int(lo):,}" if lo == hi else f"{int(lo):,}–{int(hi):,}"


def summary_markdown(table: pd.DataFrame) -> str:
    """Section 1's table: one row per variant, accuracy over seeds and cost."""
    out = pd.DataFrame({
        "Method": table["method"],
        "Variant": table["variant"],
        "Seeds": [f"{n} ({bad} failed/skipped)" if bad else f"{n}" for n, bad in zip(table["seeds"], table["not_ok"])],
        "Accuracy % (mean ± 95 % CI)": [pct(m, c) for m, c in zip(table["accuracy_pct"], table["accuracy_ci"])],
        "Misclassification %": [f"{m:.2f}" for m in table["misclass_pct"]],
        "Connections": [count(a, b) for a, b in zip(table["connections_min"], table["connections_max"])],
        "Free parameters": [count(a, b) for a, b in zip(table["free_min"], table["free_max"])],
        "Prep. ms/set (test)": table["prepare_ms"].map(num),
        "Prep. ms/set (train)": table["prepare_train_ms"].map(num),
        "Training s": table["train_s"].map(num),
        "Prediction ms/set": table["predict_ms"].map(num),
    })
    if table["pruned_max"].notna().any():  # a method that prunes ran: say how much each variant pruned
        out["Connections pruned"] = [count(a, b) if pd.notna(b) else "—"
                                     for a, b in zip(table["pruned_min"], table["pruned_max"])]
    return markdown(out)


# ---------------------------------------------------------------------------- paper vs measured
def _params(row: pd.Series) -> dict[str, Any]:
    return effective_params(row["method"], row["params"])


def _pick(table: pd.DataFrame, method: str, **want: Any) -> pd.Series | None:
    """The most accurate variant of ``method`` whose params contain ``want``."""
    rows = [r for _, r in table[table["method"] == method].iterrows()
            if all(_params(r).get(k) in (v, [v]) for k, v in want.items())]  # [v]: a one-region RFNN
    return max(rows, key=lambda r: r["accuracy_pct"]) if rows else None


def _measured(row: pd.Series | None) -> str:
    return "not run" if row is None else f"{row['variant']}: {pct(row['accuracy_pct'], row['accuracy_ci'])} %"


def _vs_point(row: pd.Series | None, value: float) -> str:
    if row is None:
        return "—"
    diff = row["accuracy_pct"] - value
    if math.isnan(row["accuracy_ci"]):
        return f"{signed(diff)} points (one seed: no CI)"
    where = "inside" if abs(diff) <= row["accuracy_ci"] else "outside"
    return f"{signed(diff)} points (paper value {where} our 95 % CI)"


def _vs_floor(row: pd.Series | None) -> str:
    if row is None:
        return "—"
    diff = row["accuracy_pct"] - paper.RFNN_FLOOR_PCT
    return f"{signed(diff)} points: {'above' if diff > 0 else 'below'} the paper's floor"


def _size(row: pd.Series | None) -> str:
    if row is None:
        return "not run"
    return f"{row['variant']}: {count(row['connections_min'], row['connections_max'])}"


def _vs_size(row: pd.Series | None, value: int) -> str:
    if row is None or pd.isna(row["connections_max"]):
        return "—"
    n = row["connections_max"]
    return f"{signed(n - value, 0)} connections ({n / value:.2f} × the paper's)"


def paper_comparison(table: pd.DataFrame) -> pd.DataFrame:
    """The paper's figures beside ours, the difference stated plainly (columns Claim, Paper, Measured, Difference)."""
    rows: list[tuple[str, str, str, str]] = []
    for k in paper.RFNN_FEATURES:
        r = _pick(table, "rfnn", features=k)
        if k == paper.RFNN_BEST_FEATURES:
            rows.append((f"RFNN {k} features, best architecture (§5)", f"{paper.RFNN_BEST_PCT:.2f} %",
                         _measured(r), _vs_point(r, paper.RFNN_BEST_PCT)))
        else:
            rows.append((f"RFNN {k} feature{'s' if k > 1 else ''} (§5)", f"better than {paper.RFNN_FLOOR_PCT:.2f} %",
                         _measured(r), _vs_floor(r)))
    rfnn = table[table["method"] == "rfnn"]
    if rfnn["variant"].nunique() > 1:  # with one architecture run, there is no best to compare
        best = rfnn.loc[rfnn["accuracy_pct"].idxmax()]
        rows.append(("Best RFNN architecture (§5)", f"{paper.RFNN_BEST_FEATURES} features", best["variant"],
                     "same" if _params(best).get("features") in (paper.RFNN_BEST_FEATURES, [paper.RFNN_BEST_FEATURES])
                     else "different"))
    koh = _pick(table, "kohonen", fine_shift=True, prune_dormant=True)  # [23]: both, §5.1
    if koh is None:
        koh = _pick(table, "kohonen", fine_shift=True)
    rows.append(("Kohonen with fine shifting (§5.1; [23] also pruned dormant nodes)", f"{paper.KOHONEN_PCT:.2f} %",
                 _measured(koh), _vs_point(koh, paper.KOHONEN_PCT)))
    best_rfnn = _pick(table, "rfnn")
    if best_rfnn is not None and koh is not None:
        gap = best_rfnn["accuracy_pct"] - koh["accuracy_pct"]
        rows.append(("Best RFNN vs Kohonen with fine shifting (§5.1)", "equal (98.89 % each)",
                     f"{best_rfnn['accuracy_pct']:.2f} % vs {koh['accuracy_pct']:.2f} %", f"RFNN {signed(gap)} points"))
        ratio = koh["prepare_ms"] / best_rfnn["prepare_ms"] if best_rfnn["prepare_ms"] > 0 else math.nan
        rows.append(("Preprocessing per test set, RFNN vs Kohonen with fine shifting (§5.1)",
                     "RFNN needs significantly less",
                     f"{num(best_rfnn['prepare_ms'])} ms vs {num(koh['prepare_ms'])} ms",
                     "n/a" if math.isnan(ratio) else f"Kohonen takes {ratio:.1f} × as long"))
    rfnn4 = _pick(table, "rfnn", features=4)
    rows.append(("RFNN 4 features: connections (§5.2)",
                 f"{paper.RFNN4_CONNECTIONS:,} ({paper.RFNN4_INPUT_TO_HIDDEN} + {paper.RFNN4_FEM_TO_OUTPUT:,})",
                 _size(rfnn4), _vs_size(rfnn4, paper.RFNN4_CONNECTIONS)))
    cnn = _pick(table, "cnn")
    rows.append(("OCR network (Säckinger [34]): connections (§5.2); ours: the cnn method",
                 f"more than {paper.OCR_CONNECTIONS:,} ({paper.OCR_HIDDEN:,} + {paper.OCR_OUTPUT:,})",
                 _size(cnn), _vs_size(cnn, paper.OCR_CONNECTIONS)))
    if rfnn4 is not None and cnn is not None and pd.notna(rfnn4["connections_max"]) \
            and pd.notna(cnn["connections_max"]):
        rows.append(("OCR network / RFNN 4 features, size ratio (§5.2)",
                     f"{paper.OCR_CONNECTIONS / paper.RFNN4_CONNECTIONS:.2f} ×",
                     f"{cnn['connections_max'] / rfnn4['connections_max']:.2f} ×", "—"))
    return pd.DataFrame(rows, columns=["Claim (paper section)", "Paper", "Measured", "Difference"])


def paper_sentence(table: pd.DataFrame) -> str | None:
    """One plain sentence on the paper's headline RFNN figure, e.g. for the report's headline."""
    r = _pick(table, "rfnn", features=paper.RFNN_BEST_FEATURES)
    if r is None:
        return None
    return (f"RFNN {paper.RFNN_BEST_FEATURES} features: paper {paper.RFNN_BEST_PCT:.2f} %, measured "
            f"{pct(r['accuracy_pct'], r['accuracy_ci'])} % ({signed(r['accuracy_pct'] - paper.RFNN_BEST_PCT)} points)")


# ---------------------------------------------------------------------------- missing / failed
def problem_cells(data: ReportData, status: str) -> pd.DataFrame:
    """One row per (variant, reason) of the cells with ``status`` ("failed" or "skipped")."""
    r = data.results[data.results["status"] == status]
    rows = []
    for (variant, error), g in r.groupby(["variant", r["error"].fillna("(no error text)")], sort=True):
        seeds = ", ".join(str(s) for s in sorted(set(g["seed"])))
        conditions = ", ".join(sorted(set(g["condition"])))
        rows.append({"Method": g["method"].iloc[0], "Variant": variant, "Seeds": seeds,
                     "Conditions": conditions, "Error" if status == "failed" else "Reason": cell_text(error)})
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------- run facts
def key_values(text: Any, key: str = "Key") -> str | None:
    """A JSON object (text) as a two-column table; ``None`` when absent or not an object."""
    if not isinstance(text, str):
        return None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError:
        return None
    if not isinstance(obj, dict) or not obj:
        return None
    frame = pd.DataFrame({key: list(obj), "Value": [cell_text(v) for v in obj.values()]})
    return markdown(frame.sort_values(key, kind="stable"))


def runs_table(runs: pd.DataFrame) -> str:
    """Every invocation of ``gslbench run`` recorded in the database, oldest first."""
    cols = {"run_id": "Run", "started_at": "Started (UTC)", "finished_at": "Finished (UTC)", "wall_s": "Wall s",
            "jobs": "Jobs", "backend": "Backend", "git_commit": "Git commit"}
    frame = runs[[c for c in cols if c in runs]].rename(columns=cols)
    if "Wall s" in frame:
        frame["Wall s"] = frame["Wall s"].map(lambda w: "n/a" if pd.isna(w) else f"{w:,.1f}")
    return markdown(frame.fillna("n/a"))


def status_counts(data: ReportData) -> str:
    """Cells (distinct cell keys) and rows per status."""
    r = data.results
    frame = pd.DataFrame({
        "Status": sorted(set(r["status"])),
    })
    frame["Cells"] = [r.loc[r["status"] == s, "cell_key"].nunique() for s in frame["Status"]]
    frame["Rows"] = [int((r["status"] == s).sum()) for s in frame["Status"]]
    return markdown(frame)
