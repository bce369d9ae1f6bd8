"""``gslbench perf recall``: per-set recall time against the number of rooms N, every method side by side.

Issue 15: matching a test set against every room's map grows linearly in N; a shortlist
(:mod:`gslbench.methods.shortlist`) aligns only the likeliest rooms. This section measures it on
the pooled rooms of the real buildings in ``../shared/buildings`` (relative to the current
folder, the repository root; without them it says so in one line and measures nothing):

- the dataset: every room of every building, one classification (``per_building = false``,
  doors closed), 16 training sets per room at the paper replication's training corruption and
  ``TEST_PER_ROOM`` test sets per room at its test corruption (15 %, 18 degrees, 10 %), seed 0;
- room subsets of N = 10, 30, 100 and all (``--n``), nested, drawn by one seeded permutation;
- per N, every method is fitted once on the subset's training sets; the same ``--sets`` test
  sets (drawn with the seed from the subset's) are then prepared and predicted by each method
  (and each variant: driftmatch and the Kohonen exhaustive, ``shortlist = 0``, and shortlisted,
  share one fit, so their fit seconds are the same figure: the shortlist is a recall-time
  switch; the Kohonen's fit then builds its per-room lookup tables too). Recall time per set is
  ``prepare`` + ``prepare_fitted`` + ``predict`` of all the sets, divided by their number
  (preprocessing included, as the harness's ``prepare_ms_per_set`` + ``predict_s``); with
  ``--repeat R`` the least of R such passes (a shared machine's noise only adds time), every
  variant alike, the passes interleaved (every variant's second after every variant's first);
- one core: BLAS/OpenMP pools, numba and torch limited to one thread for the whole section.

Printed per N and variant: fit seconds, recall ms per set (wall, and CPU time of the process:
on a busy machine the CPU time is the steadier figure), accuracy, recall@k of the shortlist
(the share of sets whose true room is on it; the method never sees the labels), and for a
shortlisted variant the sets whose prediction differs from its exhaustive twin. Target (issue
15): driftmatch at N = all within 50 ms per set and within 1 point of exhaustive. Timings on a
shared machine are noisy.

Issue 27: driftmatch and frontier are also timed with the recall kernel they had before it
(:mod:`gslbench.benchmark.perf.recall_baseline`, fit and recall, its own fit), beside today's
(:mod:`gslbench.methods.drift.placement`, :func:`gslbench.methods.drift.global_search.pyramid_candidates`);
today's row counts the sets it predicts otherwise than the old kernel (target: none, and at
N = 20 at least 5 times less recall time per set; ``docs/speed.md``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from gslbench.datasets.dataset import Run
from gslbench.datasets.errors import InputError
from gslbench.methods.base import load_method
from gslbench.methods.shortlist import shortlist_recall

from gslbench.benchmark.perf.recall_baseline import baseline_class

SHARED_BUILDINGS = Path("..") / "shared" / "buildings"
#: test sets simulated per room (the ``--sets`` timed per N are drawn from them)
TEST_PER_ROOM = 2
#: the room counts measured by default ("all": every room; 20: issue 27's target)
DEFAULT_SIZES = ("10", "20", "30", "100", "all")
#: test sets timed per N by default
DEFAULT_SETS = 60
SEED = 0


@dataclass(frozen=True)
class Variant:
    """One column of the comparison: a method, params for ``fit`` and a recall-time override."""

    label: str
    method: str
    params: dict[str, Any]
    recall_params: dict[str, Any]
    twin: str | None = None  # the variant whose predictions this one's are compared with
    baseline: bool = False  # the method with the recall kernel before issue 27 (perf/recall_baseline.py), fit included


def default_variants() -> list[Variant]:
    """driftmatch with the kernel before issue 27 and today's, exhaustive and shortlisted; the Kohonen
    exhaustive and shortlisted (one fit each); frontier with both kernels; then scancontext, rfnn, mlp, cnn."""
    from gslbench.methods.drift.classifier import DEFAULT_SHORTLIST

    k = DEFAULT_SHORTLIST
    return [
        Variant("driftmatch before #27", "driftmatch", {}, {"shortlist": 0}, baseline=True),
        Variant("driftmatch shortlist=0", "driftmatch", {}, {"shortlist": 0}, twin="driftmatch before #27"),
        Variant(f"driftmatch shortlist={k}", "driftmatch", {}, {"shortlist": k}, twin="driftmatch shortlist=0"),
        Variant("kohonen", "kohonen", {"shortlist": k}, {"shortlist": 0}),
        Variant(f"kohonen shortlist={k}", "kohonen", {"shortlist": k}, {"shortlist": k}, twin="kohonen"),
        Variant("frontier before #27", "frontier", {}, {"shortlist": 0}, baseline=True),
        Variant("frontier shortlist=0", "frontier", {}, {"shortlist": 0}, twin="frontier before #27"),
        Variant("scancontext", "scancontext", {}, {}),
        Variant("rfnn", "rfnn", {}, {}),
        Variant("mlp", "mlp", {}, {}),
        Variant("cnn", "cnn", {}, {}),
    ]


@dataclass(frozen=True)
class Row:
    """The figures of one variant at one N."""

    n_rooms: int
    label: str
    fit_s: float
    ms_per_set: float
    cpu_ms_per_set: float
    accuracy: float
    recall: float | None
    k: int | None
    differs: int | None
    twin: str | None = None


def parse_sizes(sizes: Sequence[str], n_rooms: int) -> list[int]:
    """Room counts from ``--n`` values ("all" or integers >= 1), capped at ``n_rooms``, distinct, ascending."""
    out = set()
    for text in sizes:
        if text == "all":
            out.add(n_rooms)
            continue
        try:
            value = int(text)
        except ValueError:
            raise InputError(f"--n {text!r}: must be a whole number of rooms >= 1 or 'all'") from None
        if value < 1:
            raise InputError(f"--n {text!r}: must be a whole number of rooms >= 1 or 'all'")
        out.add(min(value, n_rooms))
    return sorted(out)


def _one_core() -> Any:
    """A context in which BLAS/OpenMP, numba and torch use one thread (restored after)."""
    import contextlib

    import numba
    from threadpoolctl import threadpool_limits

    from gslbench.methods.torch_threads import one_torch_thread

    stack = contextlib.ExitStack()
    stack.enter_context(threadpool_limits(1))
    stack.enter_context(one_torch_thread())
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    stack.callback(numba.set_num_threads, before)
    return stack


def _recall_time(estimator: Any, runs: list[Run]) -> tuple[float, float, np.ndarray, Any]:
    """Wall and CPU seconds of prepare + prepare_fitted + predict of ``runs``, the predictions, the prepared X."""
    start, cpu = time.perf_counter(), time.process_time()
    X = estimator.prepare(runs)
    X = estimator.prepare_fitted(X)
    y = np.asarray(estimator.predict(X))
    return time.perf_counter() - start, time.process_time() - cpu, y, X


def measure(
    train: tuple[list[Run], np.ndarray],
    test: tuple[list[Run], np.ndarray],
    sizes: Sequence[int],
    sets: int,
    variants: Sequence[Variant],
    seed: int = SEED,
    say: Callable[[Row], None] = lambda row: None,
    repeats: int = 1,
) -> list[Row]:
    """Fit and time every variant on nested room subsets (module docstring).

    Parameters
    ----------
    train, test : (runs, labels)
        Labels 0 .. n_rooms - 1.
    sizes : sequence of int
        Room counts N (each at most n_rooms).
    sets : int
        Test sets timed per N (all of the subset's when fewer).
    variants : sequence of Variant
        Variants of one method with the same ``params`` share one fit, in order.
    say : callable
        Called with each row as soon as it is measured.
    repeats : int
        Recall passes timed per variant (>= 1), interleaved across the variants of one N; the
        least wall and CPU time are kept (each variant's rows then come after all its N's passes).
    """
    train_runs, y_train = train
    test_runs, y_test = test
    n_rooms = int(max(y_train.max(), y_test.max())) + 1
    rng = np.random.default_rng(seed)
    order = rng.permutation(n_rooms)
    rows: list[Row] = []
    for n in sizes:
        rooms = np.sort(order[:n])
        relabel = np.full(n_rooms, -1)
        relabel[rooms] = np.arange(n)
        tr = np.flatnonzero(relabel[y_train] >= 0)
        candidates = np.flatnonzero(relabel[y_test] >= 0)
        te = np.sort(rng.choice(candidates, min(sets, len(candidates)), replace=False))
        runs_tr, labels_tr = [train_runs[i] for i in tr], relabel[y_train[tr]]
        runs_te, labels_te = [test_runs[i] for i in te], relabel[y_test[te]]
        fitted: dict[tuple[str, str], tuple[Any, float]] = {}
        predictions: dict[str, np.ndarray] = {}
        passes: list[tuple[Variant, Any, float, np.ndarray, np.ndarray | None, list[float]]] = []  # ..., [least wall, CPU]
        for v in variants:
            key = (v.method, repr(sorted(v.params.items())), v.baseline)
            if key not in fitted:
                cls = load_method(v.method)
                est = (baseline_class(cls) if v.baseline else cls)(**v.params)
                start = time.perf_counter()
                est.fit(est.prepare(runs_tr), labels_tr)
                fitted[key] = est, time.perf_counter() - start
            est, fit_s = fitted[key]
            est.set_params(**v.recall_params)
            seconds, cpu, y_pred, X = _recall_time(est, runs_te)
            predictions[v.label] = y_pred
            lists = est.shortlists(X) if callable(getattr(est, "shortlists", None)) else None
            passes.append((v, est, fit_s, y_pred, lists, [seconds, cpu]))
        for _ in range(repeats - 1):  # interleaved: a slow spell of a shared machine falls on every variant alike
            for v, est, *_, least in passes:
                est.set_params(**v.recall_params)
                again = _recall_time(est, runs_te)
                least[0], least[1] = min(least[0], again[0]), min(least[1], again[1])
        for v, _, fit_s, y_pred, lists, (seconds, cpu) in passes:
            recall = None if lists is None else shortlist_recall(lists, labels_te)
            differs = None if v.twin not in predictions else int(np.sum(predictions[v.twin] != y_pred))
            row = Row(n, v.label, fit_s, seconds / len(te) * 1e3, cpu / len(te) * 1e3, float(np.mean(y_pred == labels_te)), recall,
                      None if lists is None else int(lists.shape[1]), differs, v.twin if differs is not None else None)
            rows.append(row)
            say(row)
    return rows


def format_row(row: Row) -> str:
    """One printed line of a row."""
    recall = "" if row.recall is None else f"{row.recall:8.1%} @{row.k:<4d}"
    differs = "" if row.differs is None else f" {row.differs} set(s) predicted otherwise than {row.twin}"
    return (f"{row.n_rooms:>5} {row.label:<26} {row.fit_s:>8.1f} {row.ms_per_set:>10.1f} {row.cpu_ms_per_set:>10.1f} "
            f"{row.accuracy:>9.1%} "
            f"{recall:<15}{differs}")


HEADER = f"{'N':>5} {'method':<26} {'fit s':>8} {'ms/set':>10} {'CPU ms/set':>10} {'accuracy':>9} {'recall@k':<15}"


def pooled_buildings(root: Path, test_per_room: int = TEST_PER_ROOM) -> Any:
    """Every room of the buildings under ``root`` in one dataset (module docstring), generated in memory."""
    from gslbench.datasets.buildings.generate import generate_buildings
    from gslbench.datasets.buildings.spec import BuildingsSpec

    spec = BuildingsSpec.from_mapping({
        "buildings": str(root.resolve()), "train_per_room": 16, "test_per_room": test_per_room,
        "train_corruption": {"sonar": 0.05, "rotation_deg": 9.0, "translation": 0.05},
        "test_corruption": {"sonar": 0.15, "rotation_deg": 18.0, "translation": 0.10}, "seed": SEED,
    })
    return generate_buildings(spec)


def chosen_variants(methods: Sequence[str] | None) -> list[Variant]:
    """The default variants of the named methods (every one when ``methods`` is None), in order."""
    variants = default_variants()
    if methods is None:
        return variants
    known = list(dict.fromkeys(v.method for v in variants))
    unknown = [m for m in methods if m not in known]
    if unknown or not methods:
        raise InputError(f"--methods {','.join(methods)!r}: {', '.join(unknown) or 'none given'} not timed by perf recall; "
                         f"choose from: {', '.join(known)}")
    return [v for v in variants if v.method in methods]


def main(sets: int = DEFAULT_SETS, sizes: Sequence[str] = DEFAULT_SIZES, root: Path = SHARED_BUILDINGS,
         methods: Sequence[str] | None = None, repeats: int = 1) -> None:
    """Print the figures (module docstring); ``methods`` limits the variants to those methods', ``repeats`` is ``--repeat``."""
    if sets < 1:
        raise InputError(f"--sets {sets}: must be at least 1 test set per N")
    if repeats < 1:
        raise InputError(f"--repeat {repeats}: must be at least 1 pass per variant")
    variants = chosen_variants(methods)
    if not root.is_dir():
        print(f"recall: {root} not found (run from the repository root with ../shared beside it); not measured")
        return
    start = time.perf_counter()
    data = pooled_buildings(root)
    n_rooms = len(data.rooms)
    chosen = parse_sizes(sizes, n_rooms)
    print(f"pooled buildings: {n_rooms} rooms, 16 training + {TEST_PER_ROOM} test sets each "
          f"(generated in {time.perf_counter() - start:.0f} s); N = {', '.join(map(str, chosen))}; "
          f"{sets} test sets timed per N (seed {SEED}); one core; least of {repeats} pass(es)", flush=True)
    tr, te = data.indices("train"), data.indices("test")
    print(HEADER, flush=True)
    with _one_core():
        rows = measure((data.runs("train"), data.labels[tr]), (data.runs("test"), data.labels[te]), chosen, sets,
                       variants, say=lambda row: print(format_row(row), flush=True), repeats=repeats)
    _print_exponents(rows)


def _print_exponents(rows: Sequence[Row]) -> None:
    """The slope of log(CPU ms per set) against log(N) per variant (least squares over the measured N)."""
    labels = list(dict.fromkeys(r.label for r in rows))
    parts = []
    for label in labels:
        mine = [r for r in rows if r.label == label]
        if len({r.n_rooms for r in mine}) >= 2:
            slope = np.polyfit(np.log([r.n_rooms for r in mine]), np.log([r.cpu_ms_per_set for r in mine]), 1)[0]
            parts.append(f"{label} {slope:.2f}")
    if parts:
        print("recall CPU time per set ~ N^b, b: " + "; ".join(parts), flush=True)
