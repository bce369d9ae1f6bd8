"""Running cells: test conditions, dataset preparation, and a cell as a pure function of rows.

A cell trains one method variant on one dataset's training sets and tests it on every test
condition: ``"test"`` (the dataset's own test sets) and, with ``[robustness]``, freshly
generated test sets at other corruptions, initial heading errors or furniture changes. Each
phase is timed separately (DESIGN.md, "Method interface"): ``prepare`` of the training sets,
``fit``, then per condition ``prepare`` of the test sets (after ``fit``: the Kohonen method's
fine shifting needs the trained map) and ``predict``. A cell that raises gives one
``status="failed"`` row instead; nothing is raised.

The open studies (:mod:`gslbench.benchmark.harness.dataset_options`) change what a cell sees, not how it runs:
with unknown rooms the model is trained on the other rooms, ``accuracy`` is over the test sets
of trained rooms, and every row stores each test set's top score (for the rejection trade-off);
on the digits the images are the input (no ``prepare``, preprocessing time 0).
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import time
import traceback
from collections import OrderedDict
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from gslbench.datasets.dataset import Dataset
from gslbench.datasets.simulator.generate import load_or_generate
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec
from gslbench.methods.base import load_method

from gslbench.benchmark.harness.config import CORRUPTION_AXES, SPEC_AXES, Robustness
from gslbench.benchmark.harness.matrix import Cell, canonical_json
from gslbench.benchmark.harness.schema import RESULT_COLUMNS
from gslbench.benchmark.harness.splits import UNKNOWN, Split, digits_splits, room_split


@dataclass(frozen=True)
class Condition:
    """A test condition of a cell.

    Attributes
    ----------
    name : str
        ``"test"`` or ``"robustness:<axis>=<value>"`` (axis ``none``: no corruption at all;
        the axes: :data:`gslbench.benchmark.harness.config.ROBUSTNESS_AXES`).
    spec : DatasetSpec
        The dataset whose test sets are used.
    """

    name: str
    spec: DatasetSpec


def robustness_spec(spec: DatasetSpec, corruption: Corruption | None = None, **fields: float) -> DatasetSpec:
    """Test sets only, same seed and rooms as ``spec``, at another test corruption and/or with
    other spec ``fields`` (e.g. ``start_heading_error_deg``); the training sets are not generated.

    A test set is a pure function of (seed, room, set index) and the spec (paired draws,
    :mod:`gslbench.datasets.simulator.generate`), so only the changed field differs from ``spec``'s own test sets.
    """
    changes = dict(fields) | ({} if corruption is None else {"test_corruption": corruption})
    return spec.replace(train_per_room=0, **changes)


def conditions(spec: DatasetSpec, robustness: Robustness | None) -> list[Condition]:
    """The test conditions of every cell on ``spec``.

    ``"test"`` first; then, if ``robustness`` is given, one condition per axis and value with
    that one axis replaced in the test sets (a corruption axis, or a spec field of
    :data:`~gslbench.benchmark.harness.config.SPEC_AXES`: initial heading error, furniture moved or removed),
    and ``robustness:none=0`` (all three corruption axes zero). A condition that equals the
    dataset's own test sets uses them.
    """
    out = [Condition("test", spec)]
    if robustness is None:
        return out

    def at(corruption: Corruption | None = None, **fields: float) -> DatasetSpec:
        test_only = robustness_spec(spec, corruption, **fields)
        return spec if test_only == spec.replace(train_per_room=0) else test_only

    for axis in CORRUPTION_AXES:
        for value in getattr(robustness, axis):
            corruption = dataclasses.replace(spec.test_corruption, **{axis: value})
            out.append(Condition(f"robustness:{axis}={value:g}", at(corruption)))
    for axis, field in SPEC_AXES.items():
        for value in getattr(robustness, axis):
            out.append(Condition(f"robustness:{axis}={value:g}", at(**{field: value})))
    out.append(Condition("robustness:none=0", at(Corruption(0.0, 0.0, 0.0))))
    return out


def needed_specs(cells: Sequence[Cell], robustness: Robustness | None) -> list[DatasetSpec]:
    """Every distinct rooms dataset the cells need (their own and their robustness test sets);
    none for digits cells."""
    specs: dict[str, DatasetSpec] = {}
    for cell in cells:
        if cell.options.kind == "digits":
            continue
        for cond in conditions(cell.spec, robustness):
            specs.setdefault(cond.spec.key(), cond.spec)
    return list(specs.values())


# ---------------------------------------------------------------------- datasets
_memo: OrderedDict[str, Dataset] = OrderedDict()


def cache_path(spec: DatasetSpec, cache_dir: Path) -> Path:
    """Where :func:`gslbench.datasets.simulator.generate.load_or_generate` caches ``spec``'s dataset."""
    return cache_dir / f"{spec.key()}.npz"


def ensure_dataset(spec: DatasetSpec, cache_dir: str) -> str:
    """Generate ``spec``'s dataset into ``cache_dir`` unless it is there already; return its key."""
    load_or_generate(spec, cache_dir=Path(cache_dir))
    return spec.key()


def generate_datasets(specs: Sequence[DatasetSpec], cache_dir: Path, jobs: int) -> Iterator[str]:
    """Fill the cache with the datasets of ``specs``, ``jobs`` at a time; yield each key when done.

    A process pool of its own (not joblib's reusable loky pool), so that the cells' workers
    start fresh: loky measures a worker's reference memory after its first task and restarts
    workers that outgrow it, and a dataset-generating first task would make that reference small.
    """
    if jobs == 1 or len(specs) == 1:
        for spec in specs:
            yield ensure_dataset(spec, str(cache_dir))
        return
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(specs)), mp_context=multiprocessing.get_context("spawn"))
    try:
        futures = [pool.submit(ensure_dataset, spec, str(cache_dir)) for spec in specs]
        for future in as_completed(futures):
            yield future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def load_dataset(spec: DatasetSpec, cache_dir: str | None, keep: int = 1) -> Dataset:
    """``spec``'s dataset from the cache, memoized per process (the ``keep`` most recent).

    Only what a method may see is kept in memory (the true poses and points are dropped).
    A worker that cannot see ``cache_dir`` (a Dask worker on another machine without a shared
    file system) generates the dataset itself: generation is a pure function of the spec.
    """
    key = spec.key()
    if key in _memo:
        _memo.move_to_end(key)
        return _memo[key]
    folder = Path(cache_dir) if cache_dir is not None and Path(cache_dir).is_dir() else None
    data = load_or_generate(spec, cache_dir=folder)
    data = dataclasses.replace(data, points_true=None, poses_true=np.empty((0, 3)))
    _memo[key] = data
    while len(_memo) > keep:
        _memo.popitem(last=False)
    return data


# ---------------------------------------------------------------------- rows
def _base_row(cell: Cell, cond: Condition) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(RESULT_COLUMNS)
    options, test_spec = cell.options, cond.spec
    row.update(
        cell_key=cell.key, condition=cond.name, method=cell.method, params=canonical_json(cell.params),
        variant=cell.variant, seed=cell.seed, dataset_key=options.dataset_key(test_spec), dataset_kind=options.kind,
        unknown_rooms=json.dumps(list(options.unknown_rooms)) if options.unknown_rooms else None,
    )
    if options.kind == "rooms":  # the digits have no corruption, heading or furniture
        train, test = cell.spec.train_corruption, test_spec.test_corruption
        row.update(
            train_sonar=train.sonar, train_rotation_deg=train.rotation_deg, train_translation=train.translation,
            test_sonar=test.sonar, test_rotation_deg=test.rotation_deg, test_translation=test.translation,
            start_heading_error_deg=test_spec.start_heading_error_deg,
            test_furniture_shift_m=test_spec.test_furniture_shift_m,
            test_furniture_remove=test_spec.test_furniture_remove,
        )
    return row


def skipped_row(cell: Cell, reason: str) -> dict[str, Any]:
    """The one row of a cell its method declares invalid."""
    row = _base_row(cell, Condition("test", cell.spec))
    row.update(status="skipped", error=reason)
    return row


#: the key under which a failed row carries its full traceback text to the parent process; not a
#: results column (the store keeps :data:`RESULT_COLUMNS` only): the parent writes it to ``OUT/errors.log``
TRACEBACK_KEY = "_traceback"


def _failed_row(cell: Cell, phase: str, exc: BaseException) -> dict[str, Any]:
    frame = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    where = f" (at {Path(frame.filename).name}:{frame.lineno})" if frame else ""
    message = " ".join(str(exc).split())  # one line
    row = _base_row(cell, Condition("test", cell.spec))
    row.update(status="failed", error=f"{phase}: {type(exc).__name__}: {message}{where}")
    row[TRACEBACK_KEY] = "".join(traceback.format_exception(exc))
    return row


def _ms_per_set(seconds: float, n: int) -> float | None:
    return 1000.0 * seconds / n if n else None


@dataclass
class _Phase:
    """The phase a cell is in, named in its error text if it fails."""

    name: str = "load method"


#: the estimator methods a test set's score is read from, in order of preference
SCORE_SOURCES = ("decision_function", "predict_proba")


def top_scores(estimator: Any, X: Any, n_sets: int) -> tuple[str | None, np.ndarray | None]:
    """The highest class score of each of the ``n_sets`` prepared sets ``X``, and its source.

    Returns
    -------
    source : {"decision_function", "predict_proba"} or None
        The first of :data:`SCORE_SOURCES` the estimator has; ``None`` if it has neither.
    scores : ndarray of shape (n_sets,), or None
        Higher = more confident; a threshold on it rejects a set as an unknown room.
    """
    for source in SCORE_SOURCES:
        method = getattr(estimator, source, None)
        if callable(method):
            scores = np.asarray(method(X), dtype=np.float64)
            if scores.ndim != 2 or scores.shape[0] != n_sets:
                raise ValueError(f"{source} returned shape {scores.shape} for {n_sets} sets; expected (n_sets, n_classes)")
            return source, scores.max(axis=1)
    return None, None


def _test(estimator: Any, split: Split, cond: Condition, phase: _Phase, scores: bool) -> dict[str, Any]:
    """Prepare (timed) and predict (timed) a split's test sets with a fitted estimator.

    ``accuracy`` is over the test sets of rooms the model was trained on; with ``scores``, each
    set's top score is read after the timed ``predict``.
    """
    y_true = split.labels
    phase.name = f"prepare({cond.name})"
    Xt, prepare_s = split.inputs(estimator)
    phase.name = f"predict({cond.name})"
    t0 = time.perf_counter()
    y_pred = np.asarray(estimator.predict(Xt))
    predict_s = time.perf_counter() - t0
    if y_pred.shape != y_true.shape:
        raise ValueError(f"predict returned {y_pred.shape} labels for {len(y_true)} test sets")
    known = y_true != UNKNOWN
    out = {
        "n_test": len(y_true), "accuracy": float(np.mean(y_pred[known] == y_true[known])) if known.any() else None,
        "prepare_ms_per_set": _ms_per_set(prepare_s, len(y_true)), "predict_s": predict_s,
        "rooms": json.dumps(list(split.classes)),
        "y_true": json.dumps([int(v) for v in y_true]), "y_pred": json.dumps([int(v) for v in y_pred]),
    }
    if scores:
        phase.name = f"scores({cond.name})"
        source, top = top_scores(estimator, Xt, len(y_true))
        out.update(score_source=source, scores=None if top is None else json.dumps([float(v) for v in top]))
    return out


def _test_split(cell: Cell, cond: Condition, cache_dir: str | None, keep: int, data: Dataset | None) -> Split:
    """The test split of a condition: the digits' test images, or the condition's dataset's
    test sets (the cell's own ``data`` when the condition is the cell's dataset)."""
    if cell.options.kind == "digits":
        return digits_splits(cell.seed, cell.options)[1]
    test_data = data if data is not None and cond.spec == cell.spec else load_dataset(cond.spec, cache_dir, keep)
    return room_split(test_data, "test", cell.options.unknown_rooms)


def run_cell(cell: Cell, conds: Sequence[Condition], cache_dir: str | None) -> tuple[str, list[dict[str, Any]]]:
    """Train the cell's method once and test it on every condition.

    Parameters
    ----------
    cell : Cell
    conds : sequence of Condition
        From :func:`conditions` (``"test"`` first).
    cache_dir : str or None
        The dataset cache the parent filled.

    Returns
    -------
    key : str
        ``cell.key``.
    rows : list of dict
        One row per condition (columns of :data:`gslbench.benchmark.harness.schema.RESULT_COLUMNS`), or a
        single ``"failed"`` row naming the phase and the error if anything raised (it also
        carries the full traceback under :data:`TRACEBACK_KEY`).
    """
    phase = _Phase()
    try:
        cls = load_method(cell.method)
        phase.name = "load dataset"
        keep = len({cond.spec.key() for cond in conds})  # the next cell of this seed needs the same ones
        data = None
        if cell.options.kind == "digits":
            train = digits_splits(cell.seed, cell.options)[0]
        else:
            data = load_dataset(cell.spec, cache_dir, keep)
            train = room_split(data, "train", cell.options.unknown_rooms)
        phase.name = "init"
        estimator = cls(**cell.estimator_params(cls))
        phase.name = "prepare(train)"
        X, prepare_train = train.inputs(estimator)
        phase.name = "fit"
        t0 = time.perf_counter()
        estimator.fit(X, train.labels)
        train_s = time.perf_counter() - t0
        del X
        phase.name = "synapses"
        synapses = estimator.synapses()
        rows = []
        tested: dict[str, dict[str, Any]] = {}  # dataset key -> its test results (a spec is tested once)
        for cond in conds:
            key = cond.spec.key()
            if key not in tested:
                phase.name = f"load dataset ({cond.name})"
                test = _test_split(cell, cond, cache_dir, keep, data)
                tested[key] = _test(estimator, test, cond, phase, scores=bool(cell.options.unknown_rooms))
            row = _base_row(cell, cond)
            row.update(
                tested[key], n_train=len(train), prepare_train_ms_per_set=_ms_per_set(prepare_train, len(train)),
                train_s=train_s, status="ok",
                connections=None if synapses is None else int(synapses.connections),
                free_parameters=None if synapses is None else int(synapses.free_parameters),
            )
            rows.append(row)
        return cell.key, rows
    except Exception as exc:  # noqa: BLE001 -- a failing cell is recorded, and the run goes on
        return cell.key, [_failed_row(cell, phase.name, exc)]
