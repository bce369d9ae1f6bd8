"""Data sources: what a benchmark cell trains and tests on, as plugins (the way methods are).

A data source is a class registered under the entry-point group **``gslbench.datasets``**
(the built-in ``rooms`` and ``digits`` too, in gslbench's own ``pyproject.toml``). A config
picks one with ``[dataset] source = "<name>"`` (default ``"rooms"``); the rest of the
``[dataset]`` table is the source's own keys (:attr:`DataSource.keys`), which its
:meth:`DataSource.from_table` validates. The harness never names a source: it asks the source
for its splits, its test conditions, its cache key and its own result columns.

An instance is one configured dataset at one seed (a frozen value: picklable, hashable by
:meth:`DataSource.data_key`); a cell trains on the ``"train"`` split of its source and tests on
the ``"test"`` split of the source itself and of every robustness condition
(:meth:`DataSource.at_condition`), each asked of the framework's dataset cache
(:meth:`gslbench.datasets.cache.DatasetCache.split`).
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from importlib.metadata import EntryPoint
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Mapping, Sequence

import numpy as np

from gslbench.datasets.dataset import Run
from gslbench.datasets.registry import load_each, load_registered, registered

if TYPE_CHECKING:
    from gslbench.datasets.dataset import Dataset
    from gslbench.datasets.floor_plan import OccupancyMap
    from gslbench.datasets.simulator.spec import DatasetSpec

#: the entry-point group data sources register under
ENTRY_POINT_GROUP = "gslbench.datasets"
#: the source of a ``[dataset]`` table without ``source``
DEFAULT_SOURCE = "rooms"
#: the label of a test set whose class the model was not trained on
UNKNOWN = -1


@dataclass(frozen=True)
class Split:
    """One side of a cell: a method's input and the true labels.

    A split holds either runs (the method's ``prepare`` turns them into its input, timed as
    preprocessing) or images given as they are (no preprocessing phase). Withheld classes'
    test sets keep label :data:`UNKNOWN`; the other classes are labelled 0..k-1 in
    :attr:`classes` order, the trained model's class order.

    Attributes
    ----------
    labels : ndarray of shape (n_sets,), int64
        True labels in :attr:`classes` order; :data:`UNKNOWN` for a class the model never saw.
    classes : tuple of str
        Class names, label order.
    runs : list of Run, or None
        The sets as the robot knows them, for the method's ``prepare``.
    images : ndarray of shape (n_sets, H, W), or None
        The method's input itself.
    """

    labels: np.ndarray
    classes: tuple[str, ...]
    runs: list[Run] | None = None
    images: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.labels)

    def inputs(self, estimator: Any) -> tuple[Any, float]:
        """The estimator's input ``X`` and the seconds its ``prepare`` took (0 for given images)."""
        if self.runs is None:
            return self.images, 0.0
        t0 = time.perf_counter()
        X = estimator.prepare(self.runs)
        return X, time.perf_counter() - t0


@dataclass(frozen=True)
class SimulationWork:
    """One simulated dataset, as the preflight estimate sees it.

    Attributes
    ----------
    spec : DatasetSpec
        The simulator's spec (sets per room, exploration, sonar).
    n_rooms : int
        Rooms simulated.
    widest_m : float
        The widest room's diagonal in metres (a leg is at most this long).
    what : str
        The rooms, for messages (``rooms in builtin``, ``rooms of building lab_a``).
    """

    spec: "DatasetSpec"
    n_rooms: int
    widest_m: float
    what: str


class DataSource(ABC):
    """The interface of a data source (module docstring); subclasses are frozen dataclasses.

    **What a source must say** (8 members, abstract): :attr:`name`, :attr:`keys` and
    :meth:`from_table` / :meth:`to_dict` (its ``[dataset]`` table, parsed and given back),
    :attr:`seed` / :meth:`with_seed`, :meth:`data_key` and :meth:`generate` (its data).

    **What it may say** (defaults given): :meth:`parts` (the datasets a configured source
    stands for), the robustness conditions (:attr:`axes`, :meth:`at_condition`,
    :meth:`at_training_corruption`), :meth:`floor_plan`, its own result columns
    (:attr:`columns`, :meth:`row_values`), :attr:`withheld` classes, :attr:`given_images`,
    :meth:`cell_payload`, and, for a source made of other datasets or with its own split
    rule, :meth:`needs` and :meth:`split`.

    The framework stores, verifies, memoizes and ships the datasets
    (:class:`gslbench.datasets.cache.DatasetCache`); a source never writes a file. How the
    report presents a source (nouns, gallery, setting text) is the optional
    :class:`gslbench.datasets.presentation.Presentation` protocol.

    Class attributes
    ----------------
    name : str
        The registered name (``[dataset] source``).
    keys : tuple of str
        The ``[dataset]`` keys the source accepts, besides ``source``, ``seed`` and ``seeds``
        (which the harness handles). Another key is refused before :meth:`from_table` runs.
    axes : tuple of str
        The robustness axes (:data:`gslbench.datasets.axes.AXES`) :meth:`at_condition` supports.
    columns : dict of str to str
        The source's own ``results`` columns and their SQLite types (values: :meth:`row_values`).
    given_images : bool
        Whether the splits hold the methods' input images (no ``prepare``): only image methods
        run on them, and a method's ``invalid_reason`` (phrased for the 29 x 29 room character)
        is not asked.
    """

    name: ClassVar[str]
    keys: ClassVar[tuple[str, ...]]
    axes: ClassVar[tuple[str, ...]] = ()
    columns: ClassVar[dict[str, str]] = {}
    given_images: ClassVar[bool] = False

    # ------------------------------------------------------------------ config
    @classmethod
    @abstractmethod
    def from_table(cls, table: Mapping[str, Any], config_dir: Path, where: str) -> "DataSource":
        """Validate the source's ``[dataset]`` keys; the seed is left at 0 (see :meth:`with_seed`).

        Parameters
        ----------
        table : mapping
            The ``[dataset]`` table without ``source``, ``seed`` and ``seeds``; only keys of
            :attr:`keys`.
        config_dir : Path
            The config file's folder (relative paths in the table are relative to it).
        where : str
            Prefix of error messages, e.g. ``"paper.toml: [dataset]"``.

        Raises
        ------
        InputError
            One line naming ``where``, the key, the reason and the fix.
        """

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """The parsed ``[dataset]`` keys as plain JSON data, seed left out; :meth:`from_table`
        reads it back (the report rebuilds the source from the stored config)."""

    @property
    @abstractmethod
    def seed(self) -> int:
        """The dataset seed."""

    @abstractmethod
    def with_seed(self, seed: int) -> "DataSource":
        """The same source at another seed."""

    def parts(self) -> list["DataSource"]:
        """The datasets this configured source stands for at its seed, each one a source (and one
        cell per method variant); default ``[self]``. A source whose ``[dataset]`` table describes
        several classifications (e.g. one per building, per door setting) returns one per dataset,
        each with its own :meth:`data_key` and :meth:`row_values`."""
        return [self]

    # ------------------------------------------------------------------ identity
    @abstractmethod
    def data_key(self) -> str:
        """A short stable hash of this dataset (the results' ``dataset_key``, the cache file's
        name); two sources with the same key give the same sets."""

    def cell_payload(self) -> dict[str, Any]:
        """What a cell key hashes about the data: any change to the data must change it.

        The harness hashes ``payload | {"method": ..., "params": ...}`` (canonical JSON), so
        the payload must not use the keys ``method`` and ``params``. Default: the table
        (:meth:`to_dict`), the seed and the :meth:`data_key`.
        """
        return {"dataset": {"source": self.name, **self.to_dict(), "seed": self.seed}, "data_key": self.data_key()}

    def seed_source(self) -> "DataSource":
        """The source whose cell key a cell's ``random_state`` derives from
        (:meth:`gslbench.benchmark.harness.matrix.Cell.estimator_params`). Default ``self``; a
        source whose test-only settings leave the training sets as they are (the buildings' tour
        lengths) returns itself without them, so a model trains with the same seed at each."""
        return self

    # ------------------------------------------------------------------ data
    @abstractmethod
    def generate(self) -> "Dataset":
        """Every data set of this dataset, train and test, in the npz exchange format (truth
        included): a pure function of the source (same source, same arrays on any machine).

        The framework caches it (:class:`gslbench.datasets.cache.DatasetCache`) and also writes
        it for ``gslbench generate``. A source whose :meth:`needs` are other sources is never
        asked; it may raise :class:`InputError` saying so.
        """

    def needs(self) -> list["DataSource"]:
        """The datasets this source's splits are made of, each generated and cached once however
        many sources share it (a pooled source: its parts'); default ``[self]``."""
        return [self]

    def split(self, part: str, datasets: Sequence["Dataset"]) -> Split:
        """The ``"train"`` or ``"test"`` sets as a method sees them, from the datasets of
        :meth:`needs` (in that order, without their truth arrays).

        Default: the sets of ``part`` of the one dataset (:func:`dataset_split`), the
        :attr:`withheld` classes' training sets left out.
        """
        return dataset_split(datasets[0], part, self.withheld, images=self.given_images)

    def simulation_work(self) -> tuple["SimulationWork", ...]:
        """What :meth:`generate` simulates, for the preflight estimate that every source passes
        through before anything is written (``gslbench.benchmark.harness.preflight``); it also
        validates the source's input files. Default ``()``: nothing simulated (given images)."""
        return ()

    def at_condition(self, changes: Mapping[str, float]) -> "DataSource":
        """Test sets only, with the given robustness axes set to new values.

        Returns ``self`` when the changes leave the test sets as they are (so the condition
        reuses them). Only the axes of :attr:`axes` are ever asked.
        """
        raise NotImplementedError(f"source {self.name!r} supports no robustness axis")

    def at_training_corruption(self) -> "DataSource":
        """Test sets only, at the training corruption (``[robustness] training_corruption``)."""
        raise NotImplementedError(f"source {self.name!r} has no training corruption to test at")

    def row_values(self) -> dict[str, Any]:
        """This dataset's values of the :attr:`columns` and of the axis columns of :attr:`axes`."""
        return {}

    @property
    def withheld(self) -> tuple[str, ...]:
        """Classes whose training sets are withheld (their test sets are labelled :data:`UNKNOWN`);
        when any, every row stores each test set's top score (the open-set study)."""
        return ()

    def floor_plan(self) -> "OccupancyMap | None":
        """The occupancy map of the classes a model trains on, in :attr:`Split.classes` order,
        for methods that declare ``knows = {"floor_plan"}`` (issue 16); ``None``: the source has
        none (such a method's cells then fail, naming the source)."""
        return None


def index_in_class(labels: np.ndarray) -> np.ndarray:
    """Each set's index among the sets of its class, in set order (the run number ``j`` of a room)."""
    labels = np.asarray(labels)
    index = np.zeros(len(labels), dtype=np.int64)
    for label in np.unique(labels):
        where = np.flatnonzero(labels == label)
        index[where] = np.arange(len(where))
    return index


def dataset_split(data: "Dataset", part: str, withheld: Sequence[str] = (), images: bool = False) -> Split:
    """The ``part`` sets of a dataset, without the withheld classes' training sets.

    Classes keep the dataset's order (its ``rooms``), the withheld ones left out and relabelled
    :data:`UNKNOWN`. With ``images``, the split holds the dataset's images as the methods'
    input; else its runs.

    Raises
    ------
    ValueError
        If a withheld class is not a class of ``data``.
    """
    names = [str(r) for r in data.rooms]
    missing = sorted(set(withheld) - set(names))
    if missing:
        raise ValueError(f"unknown_rooms {missing} are not rooms of the dataset ({', '.join(names)})")
    known = [i for i, name in enumerate(names) if name not in withheld]
    relabel = np.full(len(names), UNKNOWN, dtype=np.int64)
    relabel[known] = np.arange(len(known))
    index = data.indices(part)
    labels = relabel[data.labels[index]]
    if part == "train":  # the withheld classes are never trained on
        index, labels = index[labels != UNKNOWN], labels[labels != UNKNOWN]
    classes = tuple(names[i] for i in known)
    if images:
        return Split(labels=labels, classes=classes, images=data.images[index])
    tour_labels = relabel if part == "train" else None  # a training tour's rooms are told; a test tour's never
    return Split(labels=labels, classes=classes, runs=[data.run(int(i), tour_labels) for i in index])


# ---------------------------------------------------------------------- registry
def source_entry_points() -> dict[str, EntryPoint]:
    """Registered data sources by name (not imported yet), sorted by name."""
    return registered(ENTRY_POINT_GROUP)


def load_source(name: str) -> type[DataSource]:
    """Import and return the source class registered as ``name``.

    Raises
    ------
    KeyError
        If no source of that name is registered (the message lists the known names).
    """
    return load_registered(source_entry_points(), name, "data source", "sources")


def load_all_sources() -> dict[str, type[DataSource]]:
    """Every registered source that imports; each broken plugin gives one warning naming it."""
    return load_each(source_entry_points(), "data source")


def sources_supporting(axis: str) -> list[str]:
    """The registered sources whose :attr:`DataSource.axes` include ``axis``."""
    return [name for name, cls in load_all_sources().items() if axis in cls.axes]
