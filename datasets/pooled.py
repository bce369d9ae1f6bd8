"""The ``pooled`` data source: one classification over the classes of several other sources (issue 15).

Each part is another source's ``[dataset]`` table, given as ``[[dataset.part]]``; the pool's
classes are every part's classes in turn, and ``n_rooms`` draws subsets of them::

    [dataset]
    source = "pooled"
    n_rooms = [10, 30, 100, "all"]     # one dataset per value (nested subsets, drawn with the seed)
    train_per_room = 16                # keys other than part / n_rooms go to every part
    test_per_room = 18
    seeds = [0, 1]

    [[dataset.part]]
    source = "buildings"
    buildings = "../../../shared/buildings"
    per_building = false

    [[dataset.part]]
    source = "rooms"
    rooms = "builtin"
    label = "builtin"                  # class names become "builtin/<room>"

A part is validated by its own source (:meth:`DataSource.from_table`) exactly as a top-level
``[dataset]`` table would be, and must stand for one dataset (:meth:`DataSource.parts`) of
sonar runs with no withheld class. Each part's dataset is generated and cached once per seed
(:meth:`PooledSource.needs`), whatever ``n_rooms``: a subset is a selection of the pool's
classes, so the sets of a room are the same at every N. The subset of a seed is the first N
classes of one permutation of the pool drawn from that seed (its own stream): the 10 rooms lie
inside the 30, the 30 inside the 100. Parts keep their own random streams, so a part's sets
are exactly those it gives on its own.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Mapping, Sequence

import numpy as np

from gslbench.datasets.errors import InputError
from gslbench.datasets.source import DataSource, Split, load_source

if TYPE_CHECKING:
    from gslbench.datasets.dataset import Dataset

#: ``n_rooms`` value for the whole pool
ALL = "all"
#: the random stream of the subset draws (beside the dataset seed)
SUBSET_STREAM = 0x5CA1E
#: keys of the pooled source itself; every other key is given to each part
OWN_KEYS = ("part", "n_rooms")
#: keys passed on to every part (the simulated sources' shared protocol)
SHARED_KEYS = ("train_per_room", "test_per_room", "train_corruption", "test_corruption", "start_heading_error_deg",
               "sonar", "exploration")
#: a part table's own key: the prefix of its class names
LABEL_KEY = "label"


@dataclass(frozen=True)
class PooledSource(DataSource):
    """The classes of several sources pooled into one classification, subsets of N classes (module docstring).

    Attributes
    ----------
    parts_ : tuple of DataSource
        The parts, each one dataset at this source's seed.
    labels : tuple of str
        Each part's class-name prefix (``""``: its names as they are).
    n_rooms : int or "all"
        This dataset's number of classes (for a configured source: the first of :attr:`n_rooms_values`).
    n_rooms_values : tuple
        Every ``n_rooms`` of the configured source (one dataset each).
    """

    name: ClassVar[str] = "pooled"
    keys: ClassVar[tuple[str, ...]] = (*OWN_KEYS, *SHARED_KEYS)
    class_noun: ClassVar[str] = "room"

    parts_: tuple[DataSource, ...]
    labels: tuple[str, ...]
    n_rooms: int | str = ALL
    n_rooms_values: tuple[int | str, ...] = (ALL,)

    # ------------------------------------------------------------------ config
    @classmethod
    def from_table(cls, table: Mapping[str, Any], config_dir: Path, where: str) -> "PooledSource":
        """Validate ``n_rooms`` and every ``[[dataset.part]]`` (each by its own source)."""
        raw_parts = table.get("part")
        if not isinstance(raw_parts, list) or not raw_parts or not all(isinstance(p, Mapping) for p in raw_parts):
            raise InputError(f'{where}.part: missing; give one [[dataset.part]] table per source to pool, each with '
                             'its own source = "..." and keys')
        shared = {k: v for k, v in table.items() if k not in OWN_KEYS}
        parts, labels = [], []
        for i, raw in enumerate(raw_parts):
            part, label = _part(raw, shared, config_dir, f"{where}.part[{i + 1}]")
            parts.append(part)
            labels.append(label)
        values = _n_rooms(table.get("n_rooms", ALL), f"{where}.n_rooms")
        return cls(tuple(parts), tuple(labels), values[0], values)

    @property
    def seed(self) -> int:
        """The dataset seed (every part's)."""
        return self.parts_[0].seed

    def with_seed(self, seed: int) -> "PooledSource":
        """The same pool at another seed."""
        return dataclasses.replace(self, parts_=tuple(p.with_seed(seed) for p in self.parts_))

    def parts(self) -> list["PooledSource"]:
        """One dataset per ``n_rooms`` value."""
        return [dataclasses.replace(self, n_rooms=n, n_rooms_values=(n,)) for n in self.n_rooms_values]

    def to_dict(self) -> dict[str, Any]:
        """The parts' tables (with their sources and labels) and ``n_rooms``."""
        parts = [{"source": p.name, **({LABEL_KEY: label} if label else {}), **p.to_dict()}
                 for p, label in zip(self.parts_, self.labels)]
        values = list(self.n_rooms_values)
        return {"part": parts, "n_rooms": values if len(values) > 1 else values[0]}

    # ------------------------------------------------------------------ identity
    def cell_payload(self) -> dict[str, Any]:
        """Every part's payload, the labels and ``n_rooms``."""
        return {"dataset": {"source": self.name, "parts": [p.cell_payload() for p in self.parts_],
                            "labels": list(self.labels), "n_rooms": self.n_rooms}}

    def data_key(self) -> str:
        """A hash of the parts' data keys, the labels, ``n_rooms`` and the seed."""
        text = json.dumps({"parts": [p.data_key() for p in self.parts_], "labels": list(self.labels),
                           "n_rooms": self.n_rooms, "seed": self.seed}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    # ------------------------------------------------------------------ data
    def generate(self) -> "Dataset":
        """Never asked (the pool is made of its parts' datasets, :meth:`needs`).

        Raises
        ------
        InputError
            Always: ``gslbench generate`` writes one source's datasets, not a pool's.
        """
        raise InputError(f'[dataset] source = "{self.name}": its datasets are its parts\'; give `gslbench generate` '
                         "a config of one part's source instead")

    def needs(self) -> list[DataSource]:
        """The parts' datasets: generated and cached once per seed, whatever ``n_rooms``."""
        return [unit for p in self.parts_ for unit in p.needs()]

    def split(self, part: str, datasets: Sequence["Dataset"]) -> Split:
        """The ``part`` sets of the subset's classes; classes in pool order, labelled 0..N-1.

        Raises
        ------
        ValueError
            If ``n_rooms`` exceeds the pool, or two parts give the same class name.
        """
        splits, at = [], 0
        for p in self.parts_:
            n = len(p.needs())
            splits.append(p.split(part, datasets[at:at + n]))
            at += n
        classes = [f"{label}/{c}" if label else c for s, label in zip(splits, self.labels) for c in s.classes]
        if len(set(classes)) != len(classes):
            repeated = sorted({c for c in classes if classes.count(c) > 1})
            raise ValueError(f"[dataset] part: class {repeated[0]!r} is given by two parts; give the parts "
                             "distinct label = \"...\" prefixes")
        chosen = draw_subset(self.seed, self.n_rooms, len(classes))
        pool_labels = np.full(len(classes), -1, dtype=np.int64)
        pool_labels[chosen] = np.arange(len(chosen))
        labels, runs, offset = [], [], 0
        for s in splits:
            new = pool_labels[s.labels + offset]
            keep_sets = np.flatnonzero(new >= 0)
            labels.append(new[keep_sets])
            runs.extend(s.runs[i] for i in keep_sets)
            offset += len(s.classes)
        return Split(labels=np.concatenate(labels), classes=tuple(classes[i] for i in chosen), runs=runs)

    def row_values(self) -> dict[str, Any]:
        """The column values every part agrees on (e.g. the corruption)."""
        values = [p.row_values() for p in self.parts_]
        return {k: v for k, v in values[0].items() if all(k in other and other[k] == v for other in values[1:])}

    # ------------------------------------------------------------------ presentation (gslbench.datasets.presentation)
    @classmethod
    def describe_setting(cls, table: Mapping[str, Any], values: Mapping[str, list[Any]], sizes: str) -> str:
        """The parts pooled, the subset sizes and the corruption."""
        parts = table.get("part", [])
        names = ", ".join(f"{p.get('source')}" + (f" (as {p[LABEL_KEY]}/…)" if p.get(LABEL_KEY) else "") for p in parts)

        def vals(name: str) -> str:
            # the corruption is not a column of the pool's rows: read it from the parts' tables
            kind, key = name.split("_", 1)
            stated = {p.get(f"{kind}_corruption", {}).get(key) for p in parts} - {None}
            given = [v for v in values.get(name, []) if v is not None and v == v] or sorted(stated) or [None]
            return " / ".join(f"{v:g}" if isinstance(v, (int, float)) else "n/a" if v is None else str(v) for v in given)

        n_rooms = table.get("n_rooms", ALL)
        n_text = ", ".join(map(str, n_rooms)) if isinstance(n_rooms, list) else str(n_rooms)
        return (f"The main result (condition `test`): one classification over the pooled classes of {names}; "
                f"subsets of n_rooms = {n_text} classes drawn with each seed (nested); trained at C_s = "
                f"{vals('train_sonar')}, C_r = {vals('train_rotation_deg')}°, C_t = {vals('train_translation')}, "
                f"tested at C_s = {vals('test_sonar')}, C_r = {vals('test_rotation_deg')}°, C_t = "
                f"{vals('test_translation')} ({sizes}).")


# ---------------------------------------------------------------------- helpers
def draw_subset(seed: int, n_rooms: int | str, pool_size: int) -> np.ndarray:
    """Indices (ascending: pool order) of the ``n_rooms`` classes of a pool of ``pool_size`` at ``seed``.

    The first N of one permutation drawn from the seed (its own stream), so a smaller N lies
    inside a larger one.

    Raises
    ------
    ValueError
        If ``n_rooms`` exceeds the pool.
    """
    n = pool_size if n_rooms == ALL else int(n_rooms)
    if n > pool_size:
        raise ValueError(f"[dataset] n_rooms = {n}: the pool has {pool_size} rooms; choose at most {pool_size} "
                         'or "all"')
    order = np.random.default_rng(np.random.SeedSequence([seed, SUBSET_STREAM])).permutation(pool_size)
    return np.sort(order[:n])


def _part(raw: Mapping[str, Any], shared: Mapping[str, Any], config_dir: Path, where: str) -> tuple[DataSource, str]:
    """One part: its source validated on its table plus the shared keys, and its label."""
    table = dict(raw)
    name = table.pop("source", None)
    if not isinstance(name, str):
        raise InputError(f'{where}.source: missing; give the part\'s data source, e.g. source = "rooms"')
    if name == PooledSource.name:
        raise InputError(f'{where}.source = "{name}": a part cannot itself be pooled; list its parts here instead')
    label = table.pop(LABEL_KEY, "")
    if not isinstance(label, str) or "/" in label:
        raise InputError(f"{where}.{LABEL_KEY} = {label!r}: must be a text without '/' (the prefix of the part's class names)")
    for key in sorted(set(table) & set(shared)):
        raise InputError(f"{where}.{key}: also given in [dataset]; give it once (a [dataset] key applies to every part)")
    try:
        cls = load_source(name)
    except KeyError as exc:
        raise InputError(f"{where}.source: {exc.args[0]}") from None
    table |= {k: v for k, v in shared.items() if k in cls.keys}
    for key in sorted(set(table) - set(cls.keys)):
        raise InputError(f'{where}.{key}: not a key of source = "{name}"; allowed keys: '
                         f"{', '.join(sorted((*cls.keys, 'source', LABEL_KEY)))}")
    part = cls.from_table(table, config_dir, where)
    if cls.given_images:
        raise InputError(f'{where}: source = "{name}" gives images; only sources of sonar runs can be pooled')
    if len(part.parts()) != 1:
        raise InputError(f'{where}: source = "{name}" stands for {len(part.parts())} datasets here; a part must be '
                         "one (e.g. per_building = false, a single doors value)")
    if part.withheld:
        raise InputError(f"{where}: withholds classes ({', '.join(part.withheld)}); a pooled part cannot")
    if getattr(getattr(part, "spec", None), "tour_rooms", 1) != 1:
        raise InputError(f"{where}.tour_rooms: a pooled part cannot have tours (its tours' rooms would keep the part's "
                         "own labels); remove tour_rooms, or pool the buildings with per_building = false")
    return part, label


def _n_rooms(value: Any, where: str) -> tuple[int | str, ...]:
    values = value if isinstance(value, list) else [value]
    ok = values and all(v == ALL or (isinstance(v, int) and not isinstance(v, bool) and 2 <= v <= 100_000) for v in values)
    if not ok or len(set(map(str, values))) != len(values):
        raise InputError(f'{where} = {value!r}: must be "all", an integer >= 2, or a list of distinct such values, '
                         'e.g. [10, 30, 100, "all"]')
    return tuple(values)
