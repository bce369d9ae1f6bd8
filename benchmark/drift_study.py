"""The drift study (issue #6): where the paper's methods lose accuracy, and what each idea buys back.

Two tables, on the paper protocol (DatasetSpec defaults: 16 train / 18 test sets per room,
train corruption 5 % / 9 deg / 5 %, test 15 % / 18 deg / 10 %), one dataset per seed:

1. *one axis at a time*: every paper method (and the drift-robust one) tested with no test
   corruption, with only the sonar, only the rotation or only the translation corruption at the
   paper's largest test level, and with all three (the paper's condition); the training sets
   stay the same (paired draws, :mod:`gslbench.datasets.simulator.corruption`);
2. *ideas*: variants of :class:`gslbench.methods.drift.classifier.DriftMatchClassifier`, each switching one idea
   on, at the paper's condition and beyond it (twice the rotation corruption), with their cost.

Run: ``python -m gslbench.benchmark.drift_study [--seeds 0 1 2 3 4] [--methods mlp,cnn,rfnn,kohonen]``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Sequence

import numpy as np
from tabulate import tabulate

from gslbench.datasets.simulator.generate import load_or_generate
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec
from gslbench.methods.base import load_method

#: test conditions of the one-axis table: (name, corruption)
AXES = (
    ("none", Corruption(0.0, 0.0, 0.0)),
    ("sonar 15 %", Corruption(0.15, 0.0, 0.0)),
    ("rotation 18 deg", Corruption(0.0, 18.0, 0.0)),
    ("translation 10 %", Corruption(0.0, 0.0, 0.10)),
    ("paper (all three)", Corruption(0.15, 18.0, 0.10)),
)

#: test conditions of the ideas table
BEYOND = (
    ("paper 15/18/10", Corruption(0.15, 18.0, 0.10)),
    ("beyond 15/36/10", Corruption(0.15, 36.0, 0.10)),
)

#: the ideas, each a set of DriftMatchClassifier params (label, params)
IDEAS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("translation-only fine shift, pooled unregistered maps", {"rotation_range_deg": 0.0, "map_passes": 0}),
    ("translation-only fine shift, registered maps", {"rotation_range_deg": 0.0}),
    ("+ rotation search +-45 deg (the default)", {}),
    ("default, full rotation search +-180 deg", {"rotation_range_deg": 180.0}),
    ("default + per-leg chain, window 2 legs", {"leg_correction": True, "window_legs": 2}),
    ("default + per-leg chain, window 4 legs", {"leg_correction": True, "window_legs": 4}),
    ("default + per-leg chain, window 6 legs", {"leg_correction": True, "window_legs": 6}),
)


def _dataset(seed: int, test: Corruption, cache_dir: str | None):
    return load_or_generate(DatasetSpec(seed=seed, test_corruption=test), cache_dir)


def _evaluate(name: str, params: dict[str, Any], seeds: Sequence[int], conditions, cache_dir: str | None) -> dict[str, Any]:
    """Accuracy per condition (mean over seeds) and the method's cost."""
    acc = {c: [] for c, _ in conditions}
    fit_s, per_set_ms = [], []
    for seed in seeds:
        train = _dataset(seed, conditions[0][1], cache_dir)
        m = load_method(name)(**params)
        t = time.perf_counter()
        m.fit(m.prepare(train.runs("train")), train.labels[train.indices("train")])
        fit_s.append(time.perf_counter() - t)
        for cname, corruption in conditions:
            test = _dataset(seed, corruption, cache_dir)
            t = time.perf_counter()
            pred = m.predict(m.prepare(test.runs("test")))
            per_set_ms.append(1e3 * (time.perf_counter() - t) / len(test.indices("test")))
            acc[cname].append(float(np.mean(pred == test.labels[test.indices("test")])))
    return {"acc": {c: float(np.mean(v)) for c, v in acc.items()}, "fit_s": float(np.mean(fit_s)), "ms": float(np.mean(per_set_ms))}


def main(argv: Sequence[str] | None = None) -> None:
    """Print the one-axis table and the ideas table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--methods", default="mlp,cnn,rfnn,kohonen,driftmatch", help="methods of the one-axis table")
    ap.add_argument("--no-ideas", action="store_true", help="skip the ideas table")
    ap.add_argument("--cache", default=None, help="dataset cache folder (default: generate in memory)")
    args = ap.parse_args(argv)
    seeds = f"seeds {', '.join(map(str, args.seeds))}"

    rows = []
    for name in [m for m in args.methods.split(",") if m]:
        r = _evaluate(name, {}, args.seeds, AXES, args.cache)
        none = r["acc"]["none"]
        rows.append([name] + [f"{r['acc'][c]:.4f} ({r['acc'][c] - none:+.3f})" if c != "none" else f"{none:.4f}" for c, _ in AXES])
        print(f"  done {name}", flush=True)
    if rows:
        print(f"\nTest accuracy (loss against no test corruption), trained at 5 % / 9 deg / 5 %, {seeds}")
        print(tabulate(rows, headers=["method"] + [c for c, _ in AXES], tablefmt="github"))

    if not args.no_ideas:
        rows = []
        for label, params in IDEAS:
            r = _evaluate("driftmatch", params, args.seeds, BEYOND, args.cache)
            rows.append([label] + [f"{r['acc'][c]:.4f}" for c, _ in BEYOND] + [f"{r['fit_s']:.1f}", f"{r['ms']:.0f}"])
            print(f"  done {label}", flush=True)
        print(f"\nDriftMatch ideas, test accuracy, {seeds}")
        print(tabulate(rows, headers=["idea"] + [c for c, _ in BEYOND] + ["fit s", "prepare+predict ms/set"], tablefmt="github"))


if __name__ == "__main__":
    main()
