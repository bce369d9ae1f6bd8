"""The conformance check of a gslbench data source, as :func:`gslbench.methods.checks.check_method` is for methods.

:func:`check_source` runs every check on one configured source and raises ``AssertionError``
naming each failed one; :func:`run_source_checks` yields one result per check. The checks, in
order (:data:`SOURCE_CHECKS`):

- ``interface``: a :class:`~gslbench.datasets.source.DataSource` with a name, its ``[dataset]``
  keys, robustness axes of :data:`gslbench.datasets.axes.AXES` and SQLite column types;
- ``table round trip``: :meth:`~DataSource.to_dict` is plain JSON data that
  :meth:`~DataSource.from_table` reads back to the same dataset (same data key);
- ``seed``: :meth:`~DataSource.with_seed` sets the seed, and another seed is another dataset;
- ``parts``: each part is a source of the same kind and seed, with its own data key;
- ``deterministic``: generating twice gives the same arrays (the npz checksum);
- ``splits``: through the framework's cache, the train and test splits label their sets with
  the split's classes, hold runs or images as :attr:`~DataSource.given_images` says, train on
  no withheld class, and carry no truth arrays;
- ``conditions``: every axis of :attr:`~DataSource.axes` gives, at a value inside its range, a
  source of the same seed whose test split is made;
- ``row values``: :meth:`~DataSource.row_values` fills only the columns and axis columns of the
  source or of the sources it needs;
- ``floor plan``: ``None``, or an occupancy map of the training classes in split order.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

import numpy as np

from gslbench.datasets.axes import AXES
from gslbench.datasets.cache import DatasetCache
from gslbench.datasets.dataset import content_checksum
from gslbench.datasets.source import UNKNOWN, DataSource

SOURCE_CHECKS = ("interface", "table round trip", "seed", "parts", "deterministic", "splits", "conditions",
                 "row values", "floor plan")

#: the SQLite types a source's own column may have
COLUMN_TYPES = ("TEXT", "REAL", "INTEGER")


@dataclass(frozen=True)
class SourceCheckResult:
    """The outcome of one check: its name, whether it passed, and what it found."""

    name: str
    passed: bool
    detail: str


def _arrays(source: DataSource) -> str:
    """The checksum of every dataset the source needs, generated now."""
    sums = []
    for unit in source.needs():
        data = unit.generate()
        arrays = {k: getattr(data, k) for k in ("points", "offsets", "point_pose", "poses_dr", "pose_offsets", "labels",
                                                 "images", "drive_from", "drives") if getattr(data, k, None) is not None}
        sums.append(content_checksum(arrays | {"split": data.split.astype("U5"), "rooms": data.rooms.astype(str)}))
    return ",".join(sums)


def check_interface(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    cls = type(source)
    assert isinstance(source, DataSource), f"{cls.__name__} is not a gslbench.datasets.source.DataSource"
    assert isinstance(cls.name, str) and cls.name, "name: must be a non-empty str"
    assert isinstance(cls.keys, tuple) and all(isinstance(k, str) for k in cls.keys), "keys: must be a tuple of str"
    assert not {"source", "seed", "seeds"} & set(cls.keys), "keys: source, seed and seeds are the harness's"
    unknown = [a for a in cls.axes if a not in AXES]
    assert not unknown, f"axes: {unknown} are not robustness axes (gslbench.datasets.axes.AXES)"
    bad = {c: t for c, t in cls.columns.items() if t not in COLUMN_TYPES}
    assert not bad, f"columns: types {bad} are not among {COLUMN_TYPES}"
    return f"{cls.__name__} as {cls.name!r}: {len(cls.keys)} keys, {len(cls.axes)} axes, {len(cls.columns)} columns"


def check_table_round_trip(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    data = source.to_dict()
    text = json.dumps(data, sort_keys=True)
    assert json.loads(text) == data, "to_dict: not plain JSON data"
    unknown = sorted(set(data) - set(source.keys))
    assert not unknown, f"to_dict: keys {unknown} are not in keys"
    again = type(source).from_table(data, config_dir, "[dataset]").with_seed(source.seed)
    assert again.data_key() == source.data_key(), "from_table(to_dict()) gives another dataset (data key)"
    return f"{len(data)} keys read back to data key {source.data_key()}"


def check_seed(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    other = source.with_seed(source.seed + 1)
    assert other.seed == source.seed + 1, "with_seed(s).seed != s"
    assert other.data_key() != source.data_key(), "another seed gives the same data key (the seeds would repeat one dataset)"
    assert source.with_seed(source.seed).data_key() == source.data_key(), "with_seed(own seed) changes the data key"
    return f"seed {source.seed} and {other.seed}: distinct datasets"


def check_parts(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    parts = source.parts()
    assert parts, "parts(): empty"
    assert all(type(p) is type(source) and p.seed == source.seed for p in parts), "parts(): of another kind or seed"
    keys = [p.data_key() for p in parts]
    assert len(set(keys)) == len(keys), "parts(): two parts with the same data key"
    return f"{len(parts)} part(s)"


def check_deterministic(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    assert _arrays(source) == _arrays(source), "generate(): two calls gave different arrays"
    return f"{len(source.needs())} dataset(s), the same arrays twice"


def check_splits(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    cache = DatasetCache(None, keep=len(source.needs()))
    sizes = []
    for part in ("train", "test"):
        split = cache.split(source, part)
        n = len(split.classes)
        assert len(set(split.classes)) == n, f"{part}: repeated class names"
        labels = np.asarray(split.labels)
        assert labels.dtype.kind == "i" and np.all((labels >= 0) & (labels < n) | (labels == UNKNOWN)), f"{part}: labels outside 0..{n - 1}"
        if part == "train":
            assert n >= 2 and not np.any(labels == UNKNOWN), "train: needs >= 2 classes and no withheld set"
        if source.given_images:
            assert split.images is not None and split.runs is None and len(split.images) == len(labels), f"{part}: images expected"
        else:
            assert split.runs is not None and len(split.runs) == len(labels), f"{part}: runs expected"
        sizes.append(f"{len(labels)} {part}")
    for unit in source.needs():
        seen = cache.load(unit)
        assert seen.points_true is None and seen.poses_true.size == 0, "the method's dataset holds truth arrays"
    return ", ".join(sizes) + " sets"


def check_conditions(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    cache = DatasetCache(None, keep=8)
    for name in source.axes:
        axis = AXES[name]
        for value in (axis.low + (min(axis.high, 1.0) - axis.low) / 2,):  # inside every axis's range
            changed = source.at_condition({name: value})
            assert isinstance(changed, DataSource) and changed.seed == source.seed, f"at_condition({name}={value}): seed changed"
            assert len(cache.split(changed, "test")) > 0, f"at_condition({name}={value}): no test set"
    return f"{len(source.axes)} axes" if source.axes else "no robustness axis"


def check_row_values(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    allowed = {c for s in (source, *source.needs()) for c in (*s.columns, *(AXES[a].column for a in s.axes))}
    extra = sorted(set(source.row_values()) - allowed)
    assert not extra, f"row_values(): {extra} are neither columns nor axis columns"
    return f"{len(source.row_values())} values"


def check_floor_plan(source: DataSource, table: Mapping[str, Any], config_dir: Path) -> str:
    plan = source.floor_plan()
    if plan is None:
        return "none"
    classes = DatasetCache(None, keep=len(source.needs())).split(source, "train").classes
    assert tuple(plan.rooms) == tuple(classes), "floor_plan(): its rooms are not the training classes in split order"
    return f"{len(plan.rooms)} rooms"


_CHECKS: dict[str, Callable[[DataSource, Mapping[str, Any], Path], str]] = dict(zip(SOURCE_CHECKS, (
    check_interface, check_table_round_trip, check_seed, check_parts, check_deterministic, check_splits,
    check_conditions, check_row_values, check_floor_plan)))


def run_source_checks(cls: type[DataSource], table: Mapping[str, Any], config_dir: Path,
                      checks: tuple[str, ...] = SOURCE_CHECKS) -> Iterator[SourceCheckResult]:
    """Run ``checks`` on the source ``cls`` configured by ``table`` (its first part), one result each.

    Parameters
    ----------
    cls : type of DataSource
    table : mapping
        A small ``[dataset]`` table of the source (without ``source``).
    config_dir : Path
        What relative paths in ``table`` are relative to.
    checks : tuple of str
        A subset of :data:`SOURCE_CHECKS`.
    """
    source = cls.from_table(table, config_dir, "[dataset]").parts()[0]
    for name in checks:
        try:
            yield SourceCheckResult(name, True, _CHECKS[name](source, table, config_dir))
        except Exception as exc:  # noqa: BLE001 -- a check that raises fails, naming why
            yield SourceCheckResult(name, False, f"{type(exc).__name__}: {exc}")


def check_source(cls: type[DataSource], table: Mapping[str, Any], config_dir: Path,
                 checks: tuple[str, ...] = SOURCE_CHECKS) -> list[SourceCheckResult]:
    """Every check on ``cls`` (:func:`run_source_checks`); the results if all pass.

    Raises
    ------
    AssertionError
        Naming each failed check and why.
    """
    results = list(run_source_checks(cls, table, config_dir, checks))
    failed = [r for r in results if not r.passed]
    if failed:
        raise AssertionError(f"{cls.__name__} fails {len(failed)} check(s): "
                             + "; ".join(f"{r.name}: {r.detail}" for r in failed))
    return results
