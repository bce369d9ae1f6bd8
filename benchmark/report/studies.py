"""The report's sections on the paper's open studies (§5.2-5.3), each ``(ctx) -> markdown | None``.

- *Disorientation* (§1, §5.3): trained as usual, tested with a wrong initial heading belief;
- *Furniture moved or removed* (§5.3): test sets of the same rooms with obstacles displaced or gone;
- *Unknown room* (§5.3): a room never trained on must come out as unknown, not as a lookalike.

(The §5.2 comparison on handwritten digits names the paper's methods, so it lives in
:mod:`gslbench.benchmark.report.paper`.)

Each section is left out when its rows are absent; each states its finding in words, computed
from the data.
"""

from __future__ import annotations

import json
import math

import pandas as pd

from gslbench.datasets import presentation
from gslbench.datasets.axes import AXES

from gslbench.benchmark.report import data as rd
from gslbench.benchmark.report import figures as figs
from gslbench.benchmark.report import open_set as open_set
from gslbench.benchmark.report import tables as tables
from gslbench.benchmark.report.context import ReportContext, fmt_value
from gslbench.benchmark.report.tables import pct, signed


def _percent(fraction: float) -> str:
    return f"{100 * fraction:g} %"


def _chance_pct(ctx: ReportContext) -> float:
    """100 / the number of classes of the main rows (NaN when unknown)."""
    rooms = ctx.data.ok_test["rooms"].dropna()
    return 100.0 / len(json.loads(rooms.iloc[0])) if len(rooms) else math.nan


def _axis_findings(ctx: ReportContext, axis: str, curves: pd.DataFrame) -> list[str]:
    """The finding on one axis (a sentence) and its table (every variant, every tested value)."""
    c = curves[curves["axis"] == axis]
    x0, x1, unit, words = c["x"].min(), c["x"].max(), AXES[axis].unit, AXES[axis].words
    ends = []
    for variant, g in c.groupby("variant", sort=False):
        g = g.sort_values("x")
        ends.append((variant, g["accuracy_pct"].iloc[0], g["accuracy_pct"].iloc[-1]))
    top = max(ends, key=lambda e: (e[2], e[2] - e[1]))
    least = max(ends, key=lambda e: (e[2] - e[1], e[2]))
    chance = _chance_pct(ctx)
    each = "; ".join(f"{v} {a:.1f} → {b:.1f} % ({signed(b - a, 1)})" for v, a, b in ends)
    sentence = (f"**{words.capitalize()} {fmt_value(x0)}{unit} → {fmt_value(x1)}{unit}** "
                f"(accuracy on the test sets, mean over seeds): {each}. Most accurate at {fmt_value(x1)}{unit}: "
                f"**{top[0]}** ({top[2]:.1f} %); smallest loss: **{least[0]}** ({signed(least[2] - least[1], 1)} points)"
                + (f"; chance is {chance:.0f} %." if not math.isnan(chance) else "."))
    wide = c.assign(cell=[pct(m, ci) for m, ci in zip(c["accuracy_pct"], c["accuracy_ci"])])
    wide = wide.pivot_table(index="variant", columns="x", values="cell", aggfunc="first", sort=False)
    wide.columns = [f"{fmt_value(x)}{unit}" for x in wide.columns]
    wide = wide.reset_index().rename(columns={"variant": "Variant"}).fillna("—")
    return [sentence, "", f"Accuracy % (mean ± 95 % CI) at each {words}:", "", tables.markdown(wide)]


def _axis_study(ctx: ReportContext, axes: tuple[str, ...], title: str, intro: str) -> str | None:
    present = [a for a in axes if ctx.data.results["condition"].str.startswith(f"robustness:{a}=").any()]
    if not present or ctx.table.empty:
        return None
    curves = rd.robustness(ctx.data, ctx.table)  # every variant, not only the best of each method
    lines = [f"## {title}", "", intro]
    for axis in present:
        if (curves["axis"] == axis).any():
            lines += [""] + _axis_findings(ctx, axis, curves)
    return "\n".join(lines)


def disorientation(ctx: ReportContext) -> str | None:
    """Open study: accuracy vs the lost robot's initial heading error (§1, §5.3)."""
    return _axis_study(ctx, ("start_heading_error_deg",), "Open study: disorientation", (
        "A lost robot may also be disoriented (§1: rotation invariance, \"through the course of becoming lost, a "
        "robot can also become disoriented\"). The models are trained as usual; only the test sets start with a "
        "heading belief that is wrong by up to e degrees (uniform in ±e), so the dead-reckoned map, and with it the "
        "room character, is turned by that error (and the corner the robot believes to be south-west is another). The curves are in [Robustness](#robustness)."))


def furniture(ctx: ReportContext) -> str | None:
    """Open study: accuracy when the test rooms' furniture is moved or removed (§5.3)."""
    return _axis_study(ctx, ("furniture_shift_m", "furniture_remove"), "Open study: furniture moved or removed", (
        "§5.3: \"The addition of new furniture or the rearrangement of existing furniture will change the signature "
        "character of the room. How much the character changes and the effect it has on recognition is "
        f"situational.\" {presentation.furniture_changes(ctx.data.source)} The curves are in [Robustness](#robustness)."))


def unknown_room(ctx: ReportContext) -> str | None:
    """Open study: rejecting a room never trained on, by a threshold on each method's top score (§5.3)."""
    rows = open_set.open_set_rows(ctx.data)
    if rows.empty:
        return None
    names = ", ".join(open_set.unknown_room_names(ctx.data))
    table = open_set.summary(ctx.data, ctx.table)
    lines = ["## Open study: unknown room", "",
             f"§5.3 leaves \"the effects of other unknown objects\" untested; here the object is a whole room. The "
             f"models are trained without **{names}**; its test sets stay and must be reported as unknown, not as "
             "their nearest lookalike. A test set is accepted when the method's top class score reaches a threshold "
             "(else rejected as unknown); sweeping the threshold trades the acceptance of the known rooms against "
             "the rejection of the unknown one. Curves are per seed (each seed a separately trained model), averaged "
             "at equal known acceptance; the operating point accepts "
             f"{_percent(open_set.OPERATING_ACCEPTANCE)} of the known rooms' test sets. Thresholds are read off the test "
             "sets' own scores: this describes the trade-off; a robot would set its threshold on held-out sets of "
             "its known rooms."]
    scored = table[table["source"].notna()]
    unscored = table[table["source"].isna()]
    if len(scored):
        best = scored.loc[scored["rejected"].idxmax()]
        lines += ["", f"**Finding:** at {_percent(open_set.OPERATING_ACCEPTANCE)} known acceptance, **{best['variant']}** "
                  f"rejects the most unknown sets, {pct(best['rejected'], best['rejected_ci'])} % (AUROC "
                  f"{best['auroc']:.3f}); " + "; ".join(
                      f"{r['variant']} {r['rejected']:.1f} %" for _, r in scored.iterrows() if r["variant"] != best["variant"])
                  + ". Without a threshold every unknown set is taken for a trained room (most often: "
                  f"{best['taken_for']} for {best['variant']})."]
        curves = open_set.curves(ctx.data, ctx.best[ctx.best["variant"].isin(scored["variant"])])
        caption = ("Unknown-room trade-off, one line per method (its best variant on the known rooms): left, the "
                   "fraction of the unknown room's test sets rejected vs the fraction of known rooms' test sets "
                   "accepted, as the threshold on the top score falls; right, accuracy on the accepted known sets. "
                   "Mean over seeds at equal acceptance; dotted: the operating point.")
        lines += ["", ctx.figure("unknown_room.png", caption, lambda p: figs.open_set_figure(p, curves, ctx.colors))]
    for _, r in unscored.iterrows():
        lines += ["", f"- **{r['variant']}** has neither `decision_function` nor `predict_proba`: it has no score to "
                  "threshold, so it cannot reject; every unknown set is taken for a trained room."]
    shown = pd.DataFrame({
        "Variant": table["variant"], "Score": table["source"].fillna("none"),
        "AUROC": [tables.num(a) + ("" if math.isnan(c) else f" ± {c:.3f}") for a, c in zip(table["auroc"], table["auroc_ci"])],
        f"Known accepted % (target {_percent(open_set.OPERATING_ACCEPTANCE)})": [pct(m, c) for m, c in zip(table["accepted"], table["accepted_ci"])],
        "Unknown rejected %": [pct(m, c) for m, c in zip(table["rejected"], table["rejected_ci"])],
        "Known accepted %, threshold from training": [_pct_or_na(m, c) for m, c in zip(table["train_accepted"], table["train_accepted_ci"])],
        "Unknown accepted % (false positives), threshold from training": [
            _pct_or_na(m, c) for m, c in zip(table["train_false_positive"], table["train_false_positive_ci"])],
        "Accuracy of accepted known %": [pct(m, c) for m, c in zip(table["accuracy"], table["accuracy_ci"])],
        "Known accuracy, no threshold %": [pct(m, c) for m, c in zip(table["closed_pct"], table["closed_ci"])],
        "Unknown taken for (no threshold)": table["taken_for"],
    })
    lines += ["", "Mean ± 95 % CI over seeds. AUROC: the probability that a known room's test set scores above the "
              "unknown room's (1 = perfect separation, 0.5 = none). The operating point's own threshold is read off "
              "the test scores (it describes the trade-off); *threshold from training* is the one a robot could "
              "use: chosen by 4-fold cross-validation over the training sets to accept "
              f"{_percent(open_set.OPERATING_ACCEPTANCE)} of them, then applied to the test sets.", "",
              tables.markdown(shown)]
    return "\n".join(lines)


def _pct_or_na(mean: float, ci: float) -> str:
    return "n/a" if math.isnan(mean) else pct(mean, ci)
