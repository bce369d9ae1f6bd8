"""The report's sections on the paper's open studies (§5.2-5.3), each ``(ctx) -> markdown | None``.

- *Disorientation* (§1, §5.3): trained as usual, tested with a wrong initial heading belief;
- *Furniture moved or removed* (§5.3): test sets of the same rooms with obstacles displaced or gone;
- *Unknown room* (§5.3): a room never trained on must come out as unknown, not as a lookalike;
- *Handwritten digits* (§5.2): the RFNN beside the LeNet-style network on real handwriting.

Each section is left out when its rows are absent; each states its finding in words, computed
from the data.
"""

from __future__ import annotations

import json
import math
import re

import pandas as pd

from gslbench.benchmark.report import data as rd
from gslbench.benchmark.report import figures as figs
from gslbench.benchmark.report import open_set as open_set
from gslbench.benchmark.report import tables as tables
from gslbench.datasets.digits.images import DIGIT_NAMES, digit_split
from gslbench.benchmark.report.context import ReportContext, fmt_value
from gslbench.benchmark.report.tables import pct, signed

#: the unit written after an axis value
UNITS = {"start_heading_error_deg": "°", "furniture_shift_m": " m", "furniture_remove": ""}
#: how the finding names an axis
AXIS_WORDS = {"start_heading_error_deg": "initial heading error",
              "furniture_shift_m": "furniture moved by up to",
              "furniture_remove": "probability of removing each obstacle"}


def _percent(fraction: float) -> str:
    return f"{100 * fraction:g} %"


def _chance_pct(ctx: ReportContext) -> float:
    """100 / the number of classes of the main rows (NaN when unknown)."""
    rooms = ctx.data.ok_test["rooms"].dropna()
    return 100.0 / len(json.loads(rooms.iloc[0])) if len(rooms) else math.nan


def _axis_findings(ctx: ReportContext, axis: str, curves: pd.DataFrame) -> list[str]:
    """The finding on one axis (a sentence) and its table (every variant, every tested value)."""
    c = curves[curves["axis"] == axis]
    x0, x1, unit = c["x"].min(), c["x"].max(), UNITS[axis]
    ends = []
    for variant, g in c.groupby("variant", sort=False):
        g = g.sort_values("x")
        ends.append((variant, g["accuracy_pct"].iloc[0], g["accuracy_pct"].iloc[-1]))
    top = max(ends, key=lambda e: (e[2], e[2] - e[1]))
    least = max(ends, key=lambda e: (e[2] - e[1], e[2]))
    chance = _chance_pct(ctx)
    each = "; ".join(f"{v} {a:.1f} → {b:.1f} % ({signed(b - a, 1)})" for v, a, b in ends)
    sentence = (f"**{AXIS_WORDS[axis].capitalize()} {fmt_value(x0)}{unit} → {fmt_value(x1)}{unit}** "
                f"(accuracy on the test sets, mean over seeds): {each}. Most accurate at {fmt_value(x1)}{unit}: "
                f"**{top[0]}** ({top[2]:.1f} %); smallest loss: **{least[0]}** ({signed(least[2] - least[1], 1)} points)"
                + (f"; chance is {chance:.0f} %." if not math.isnan(chance) else "."))
    wide = c.assign(cell=[pct(m, ci) for m, ci in zip(c["accuracy_pct"], c["accuracy_ci"])])
    wide = wide.pivot_table(index="variant", columns="x", values="cell", aggfunc="first", sort=False)
    wide.columns = [f"{fmt_value(x)}{unit}" for x in wide.columns]
    wide = wide.reset_index().rename(columns={"variant": "Variant"}).fillna("—")
    return [sentence, "", f"Accuracy % (mean ± 95 % CI) at each {AXIS_WORDS[axis]}:", "", tables.markdown(wide)]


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
        "situational.\" The models are trained on the rooms as their files give them; the test sets come from the "
        "same rooms with each obstacle moved by a random offset of up to d metres (kept clear of walls and other "
        "obstacles), or removed with probability p. The curves are in [Robustness](#robustness)."))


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


def _rfnn_features(ctx: ReportContext) -> pd.DataFrame:
    """The RFNN variants by feature count: ``features, accuracy_pct, accuracy_ci, series``."""
    rows = []
    for _, r in ctx.table[ctx.table["method"] == "rfnn"].iterrows():
        features = rd.effective_params("rfnn", r["params"]).get("features")
        if isinstance(features, list) and len(features) == 1:
            features = features[0]
        if isinstance(features, int) and not isinstance(features, bool):
            series = re.sub(r"\s*features=\S+", "", r["variant"])  # the variant's label without its feature count
            rows.append({"features": features, "accuracy_pct": r["accuracy_pct"], "accuracy_ci": r["accuracy_ci"],
                         "series": series})
    return pd.DataFrame(rows, columns=["features", "accuracy_pct", "accuracy_ci", "series"])


def _paired(ctx: ReportContext, a: pd.Series, b: pd.Series) -> tuple[float, float, int]:
    """Mean and 95 % CI of accuracy(a) - accuracy(b) in points over the seeds both ran (the same split)."""
    t = ctx.data.ok_test
    acc = [t[(t["method"] == v["method"]) & (t["params"] == v["params"])].set_index("seed")["accuracy"] for v in (a, b)]
    both = acc[0].index.intersection(acc[1].index)
    diff = 100.0 * (acc[0][both].astype(float) - acc[1][both].astype(float))
    return (*rd.mean_ci(diff), len(both))


def _digits_finding(ctx: ReportContext) -> str:
    best = {m: g.iloc[0] for m, g in ctx.ranked.groupby("method", sort=False)}
    if "rfnn" not in best:
        return "No RFNN variant has a result, so the question stays open."
    rfnn = best["rfnn"]
    parts = [f"Best RFNN: **{rfnn['variant']}**, {pct(rfnn['accuracy_pct'], rfnn['accuracy_ci'])} % with "
             f"{tables.count(rfnn['connections_min'], rfnn['connections_max'])} connections"]
    for method, other in sorted(best.items(), key=lambda kv: kv[0] != "cnn"):  # the LeNet-style network first
        if method == "rfnn":
            continue
        diff, ci, n = _paired(ctx, rfnn, other)
        if math.isnan(ci):
            verdict = "one seed: no CI"
        elif abs(diff) <= ci:
            verdict = "the paired 95 % CI includes 0: no clear difference"
        else:
            verdict = f"the paired 95 % CI excludes 0: {'RFNN' if diff > 0 else method} is better"
        parts.append(f"{other['variant']} {pct(other['accuracy_pct'], other['accuracy_ci'])} % with "
                     f"{tables.count(other['connections_min'], other['connections_max'])} connections: RFNN "
                     f"{signed(diff)} ± {'n/a' if math.isnan(ci) else f'{ci:.2f}'} points over {n} paired seeds "
                     f"({verdict})")
    return "**Finding:** " + "; ".join(parts) + "."


def digits(ctx: ReportContext) -> str | None:
    """Open study: RFNN with 1-4 features vs the CNN and MLP on real handwritten digits (§5.2)."""
    if ctx.data.kind != "digits" or ctx.table.empty:
        return None
    dataset = ctx.data.config.get("dataset", {})
    binary = bool(dataset.get("digits_binary", True))
    t = ctx.data.ok_test
    lines = ["## Open study: handwritten digits", "",
             "§5.2 asks whether the RFNN \"can perform as well as the OCR network on the same handwritten data\" and "
             "leaves it to future research. The data: scikit-learn's bundled handwritten digits (1797 images of "
             "8 × 8, each pixel a 0-16 count of a 4 × 4 block of a 32 × 32 bitmap), "
             + ("binarized at ≥ 8, as the OCR network of §5.2 reads binary images" if binary
                else "counts scaled to [0, 1]")
             + f"; per seed a stratified split into {tables.count(t['n_train'].min(), t['n_train'].max())} training "
             f"and {tables.count(t['n_test'].min(), t['n_test'].max())} test images. The images are the input: no "
             "gross shifting or digitization (preprocessing time 0). The LeNet-style `cnn` stands for LeCun's OCR "
             "network; every method runs with the parameters the config gives for 8 × 8 input.",
             "", _digits_finding(ctx)]
    rfnn = _rfnn_features(ctx)
    others = ctx.best[ctx.best["method"] != "rfnn"]
    caption = ("Accuracy on the test digits vs the RFNN's number of features (points, bars 95 % CI over seeds) and "
               "the best variant of each other image method (lines, bands 95 % CI).")
    lines += ["", ctx.figure("digits_accuracy.png", caption, lambda p: figs.digits_figure(p, rfnn, others, ctx.colors))]
    seeds = sorted(set(int(s) for s in t["seed"]))
    x, y, _, _ = digit_split(seeds[0], binary, float(dataset.get("digits_test_fraction", 0.5)))
    samples = [x[list(y).index(d)] for d in range(len(DIGIT_NAMES))]
    caption = f"The first training image of each digit (seed {seeds[0]}) as the methods see it."
    lines += ["", ctx.figure("digit_samples.png", caption,
                             lambda p: figs.digit_samples_figure(p, samples, DIGIT_NAMES))]
    return "\n".join(lines)
