"""The ``rooms`` data source: the paper's simulated sonar rooms (the default source).

Its ``[dataset]`` keys are the :class:`~gslbench.datasets.simulator.spec.DatasetSpec` fields
(rooms folder, sets per room, corruption, sonar, exploration, initial heading error, test
furniture changes) and ``unknown_rooms = ["storage"]`` (§5.3, "the effects of other unknown
objects ... have not yet been tested"): those rooms' training sets are withheld, their test
sets stay, labelled -1 (unknown), and the trained model knows the other rooms only.
``validation = k`` (tuning studies): each room's last ``k`` training runs are the test split (a
validation split; ``test_per_room`` must be 0, so no test set is generated or seen).
It supports every robustness axis of :data:`gslbench.datasets.axes.AXES` (not with ``validation``).
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from gslbench.datasets.axes import AXES, CORRUPTION_AXES
from gslbench.datasets.characters import SPACE_HEIGHT_M, SPACE_WIDTH_M
from gslbench.datasets.dataset import Dataset
from gslbench.datasets.errors import InputError
from gslbench.datasets.floor_plan import OccupancyMap
from gslbench.datasets.presentation import Gallery
from gslbench.datasets.source import DataSource, SimulationWork, Split, dataset_split
from gslbench.datasets.simulator.spec import SONAR_FAULTS, Corruption, DatasetSpec

#: the robustness axes that set a DatasetSpec field of the test sets (the others: test_corruption)
SPEC_FIELDS = {"start_heading_error_deg": "start_heading_error_deg", "furniture_shift_m": "test_furniture_shift_m",
               "furniture_remove": "test_furniture_remove"}

@dataclass(frozen=True)
class RoomsSource(DataSource):
    """Simulated rooms (module docstring).

    Attributes
    ----------
    spec : DatasetSpec
        The generator's spec (rooms folder resolved, seed included).
    unknown_rooms : tuple of str
        Rooms whose training sets are withheld.
    validation : int
        Training runs per room held out as the test split (0: the dataset's own test sets).
    """

    name: ClassVar[str] = "rooms"
    keys: ClassVar[tuple[str, ...]] = (*(f.name for f in fields(DatasetSpec) if f.name != "seed"), "unknown_rooms",
                                       "validation")
    axes: ClassVar[tuple[str, ...]] = tuple(a for a in AXES if a in (*CORRUPTION_AXES, *SPEC_FIELDS, *SONAR_FAULTS))
    columns: ClassVar[dict[str, str]] = {"train_sonar": "REAL", "train_rotation_deg": "REAL", "train_translation": "REAL",
                                         "train_corruption_mix": "TEXT"}
    gallery_title: ClassVar[str | None] = "Room characters"
    class_noun: ClassVar[str] = "room"

    spec: DatasetSpec = field(default_factory=DatasetSpec)
    unknown_rooms: tuple[str, ...] = ()
    validation: int = 0

    # ------------------------------------------------------------------ config
    @classmethod
    def from_table(cls, table: Mapping[str, Any], config_dir: Path, where: str) -> "RoomsSource":
        """The spec (rooms folder relative to ``config_dir``, which must exist) and unknown rooms."""
        spec = DatasetSpec.from_mapping({k: v for k, v in table.items() if k not in ("unknown_rooms", "validation")},
                                        where=where)
        spec = resolve_rooms(spec, config_dir, where)
        return cls(spec=spec, unknown_rooms=_unknown_rooms(table.get("unknown_rooms", []), spec, where),
                   validation=_validation(table.get("validation", 0), spec, where))

    @property
    def seed(self) -> int:
        """The dataset seed."""
        return self.spec.seed

    def with_seed(self, seed: int) -> "RoomsSource":
        """The same rooms protocol at another seed."""
        return dataclasses.replace(self, spec=self.spec.replace(seed=seed))

    def to_dict(self) -> dict[str, Any]:
        """The spec's fields (seed left out), and ``unknown_rooms`` when set."""
        d = {k: v for k, v in self.spec.to_dict().items() if k != "seed"}
        return d | self._options()

    def _options(self) -> dict[str, Any]:
        """``unknown_rooms`` and ``validation`` when set (at their defaults they add nothing to keys)."""
        return (({"unknown_rooms": list(self.unknown_rooms)} if self.unknown_rooms else {})
                | ({"validation": self.validation} if self.validation else {}))

    # ------------------------------------------------------------------ identity
    def cell_payload(self) -> dict[str, Any]:
        """The spec, the unknown rooms when set, and the room files' digest (``spec.key()``).

        Exactly what cell keys hashed before data sources were plugins, so that every existing
        config keeps its cell keys, derived seeds and results.
        """
        return {"dataset": self.spec.to_dict() | self._options(), "rooms": self.spec.key()}

    def data_key(self) -> str:
        """``spec.key()``: the spec and the room files' contents (with ``validation``, a hash of
        both: the held-out split is another test split of the same dataset)."""
        if not self.validation:
            return self.spec.key()
        return hashlib.sha256(f"{self.spec.key()}:validation={self.validation}".encode()).hexdigest()[:16]

    # ------------------------------------------------------------------ data
    def generate(self) -> Dataset:
        """The spec's data sets (train and test), truth included."""
        from gslbench.datasets.simulator.generate import generate

        return generate(self.spec)

    def needs(self) -> list[DataSource]:
        """The spec's one dataset (the same for every ``unknown_rooms`` and ``validation``: a
        source without them, whose data key is ``spec.key()``)."""
        return [dataclasses.replace(self, unknown_rooms=(), validation=0)]

    def split(self, part: str, datasets: Sequence[Dataset]) -> Split:
        """The ``part`` sets, without the unknown rooms' training sets (with ``validation``, the
        training sets split into the fitted part and the held-out test part)."""
        data = datasets[0]
        if not self.validation:
            return room_split(data, part, self.unknown_rooms)
        fitted, held_out = validation_splits(room_split(data, "train", self.unknown_rooms), self.validation)
        return fitted if part == "train" else held_out

    def simulation_work(self) -> tuple[SimulationWork, ...]:
        """The spec's rooms (loaded: a bad room file is refused here, before anything is written)."""
        from gslbench.datasets.rooms import load_rooms

        rooms = load_rooms(self.spec.rooms)
        widest = max(float(np.hypot(*np.ptp(r.boundary, axis=0))) for r in rooms)
        return (SimulationWork(self.spec, len(rooms), widest, f"rooms {widest:.1f} m across"),)

    def at_condition(self, changes: Mapping[str, float]) -> "RoomsSource":
        """Test sets only, same seed and rooms, with the axes changed (corruption or spec fields).

        A test set is a pure function of (seed, room, set index) and the spec (paired draws,
        :mod:`gslbench.datasets.simulator.generate`), so only the changed field differs from the
        own test sets; the training sets are not generated.
        """
        if self.validation:
            raise InputError("[dataset] validation: the test split is held-out training runs; it has no "
                             "robustness conditions: remove [robustness] or validation")
        corruption = dataclasses.replace(self.spec.test_corruption,
                                         **{a: v for a, v in changes.items() if a in CORRUPTION_AXES})
        others = {SPEC_FIELDS[a]: v for a, v in changes.items() if a in SPEC_FIELDS}
        sonar = dataclasses.replace(self.spec.sonar, **{a: v for a, v in changes.items() if a in SONAR_FAULTS})
        test_only = self.spec.replace(train_per_room=0, test_corruption=corruption, sonar=sonar, **others)
        if test_only == self.spec.replace(train_per_room=0):
            return self
        return dataclasses.replace(self, spec=test_only)

    def at_training_corruption(self) -> "RoomsSource":
        """Test sets only at the training corruption (paired draws, as :meth:`at_condition`)."""
        return self.at_condition(dataclasses.asdict(self.spec.train_corruption))

    def row_values(self) -> dict[str, Any]:
        """Training and test corruption (with ``validation``: the training corruption, the held-out
        runs' own), initial heading error, furniture changes, sonar faults."""
        train, test, spec = self.spec.train_corruption, self.spec.test_corruption, self.spec
        if self.validation:
            test = train
        return {
            "train_sonar": train.sonar, "train_rotation_deg": train.rotation_deg, "train_translation": train.translation,
            "test_sonar": test.sonar, "test_rotation_deg": test.rotation_deg, "test_translation": test.translation,
            "start_heading_error_deg": spec.start_heading_error_deg,
            "test_furniture_shift_m": spec.test_furniture_shift_m, "test_furniture_remove": spec.test_furniture_remove,
            "test_dropout_rate": spec.sonar.dropout_rate, "test_false_echo_rate": spec.sonar.false_echo_rate,
            "train_corruption_mix": mix_text(spec),
        }

    @property
    def withheld(self) -> tuple[str, ...]:
        """The unknown rooms."""
        return self.unknown_rooms

    # ------------------------------------------------------------------ presentation (gslbench.datasets.presentation)
    @classmethod
    def describe_setting(cls, table: Mapping[str, Any], values: Mapping[str, list[Any]], sizes: str) -> str:
        """"trained at C_s = .., tested at .. (sizes per seed)", and a note on withheld rooms."""
        setting = []
        for split in ("train", "test"):
            s, r, c = (_vals(values.get(f"{split}_{a}", [])) for a in ("sonar", "rotation_deg", "translation"))
            setting.append(f"C_s = {s}, C_r = {r}°, C_t = {c}")
        text = f"The main result (condition `test`): trained at {setting[0]}, tested at {setting[1]} ({sizes} per seed)."
        mixes = [m for m in values.get("train_corruption_mix", []) if isinstance(m, str) and m]
        if mixes:
            text += f" Mixed training set: each training run at one of {' / '.join(mixes)}, drawn per run (the `train_*` columns: the widest)."
        if values.get("unknown_rooms"):
            text += (" Rooms withheld from training (see [Open study: unknown room](#open-study-unknown-room)) are "
                     "left out of the accuracy: it is over the test sets of trained rooms.")
        return text

    def gallery(self) -> Gallery:
        """One character per room without corruption, at the training and at the test corruption
        (paper figures 1 and 4), one set per room and split."""
        from gslbench.datasets.simulator.generate import generate

        spec = self.spec.replace(train_per_room=1, test_per_room=1)
        clean = generate(spec.replace(train_corruption=Corruption(), test_corruption=Corruption(), train_corruption_mix=()))
        noisy = generate(spec)
        rooms = [str(r) for r in noisy.rooms]
        rows = [("no corruption\n" + _corruption_label(Corruption()), _per_room(clean, "train", len(rooms))),
                ("train\n" + (f"mixed: {mix_text(spec)}" if spec.train_corruption_mix else _corruption_label(spec.train_corruption)),
                 _per_room(noisy, "train", len(rooms))),
                ("test\n" + _corruption_label(spec.test_corruption), _per_room(noisy, "test", len(rooms)))]
        caption = (f"Each room's 29 x 29 room character (16 m x 12.7 m, south at the bottom; paper figures 1 and 4): "
                   f"one data set per room generated from the run's [dataset] table with seed {spec.seed}, without "
                   "corruption, at the training corruption and at the test corruption.")
        # row 0 of a character is the south edge (§4.3): drawn at the bottom, spanning the problem space
        return Gallery(caption=caption, classes=rooms, rows=rows, origin="lower",
                       extent=(0.0, SPACE_WIDTH_M, 0.0, SPACE_HEIGHT_M))

    def floor_plan(self) -> OccupancyMap:
        """The trained rooms (the unknown ones left out), side by side in one occupancy grid
        (:func:`gslbench.datasets.rooms.floor_plan.room_set_floor_plan`)."""
        from gslbench.datasets.rooms import load_rooms
        from gslbench.datasets.rooms.floor_plan import room_set_floor_plan

        return room_set_floor_plan([r for r in load_rooms(self.spec.rooms) if r.name not in self.unknown_rooms])


# ---------------------------------------------------------------------- helpers
def resolve_rooms(spec: DatasetSpec, config_dir: Path, where: str) -> DatasetSpec:
    """A rooms folder is relative to the config file's folder; it must exist (each one of a
    list of room sets too)."""
    sources = spec.rooms if isinstance(spec.rooms, tuple) else (spec.rooms,)
    resolved = []
    for source in sources:
        if source == "builtin":
            resolved.append(source)
            continue
        folder = Path(source).expanduser()
        if not folder.is_absolute():
            folder = (config_dir / folder).resolve()
        if not folder.is_dir():
            raise InputError(
                f"{where}.rooms = {source!r}: no such folder ({folder}); "
                'give "builtin" or a folder of room JSON files (relative to the config file)'
            )
        resolved.append(str(folder))
    return spec.replace(rooms=tuple(resolved) if isinstance(spec.rooms, tuple) else resolved[0])


def _unknown_rooms(value: Any, spec: DatasetSpec, where: str) -> tuple[str, ...]:
    from gslbench.datasets.rooms import load_rooms

    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(f'{where}.unknown_rooms = {value!r}: must be a list of room names, e.g. ["storage"]')
    if not value:
        return ()
    if len(set(value)) != len(value):
        raise InputError(f"{where}.unknown_rooms = {value!r}: repeats a room; list each room once")
    names = [room.name for room in load_rooms(spec.rooms)]
    for name in value:
        if name not in names:
            raise InputError(f"{where}.unknown_rooms: {name!r} is not a room of the set; choose from {', '.join(names)}")
    if len(names) - len(value) < 2:
        raise InputError(f"{where}.unknown_rooms = {value!r}: leaves {len(names) - len(value)} known room(s); "
                         "a classifier needs at least 2, so withhold fewer rooms")
    return tuple(value)


def _validation(value: Any, spec: DatasetSpec, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(f"{where}.validation = {value!r}: must be an integer >= 0 (training runs per room held out)")
    if value and not value < spec.train_per_room:
        raise InputError(f"{where}.validation = {value}: must be below train_per_room ({spec.train_per_room}), "
                         "so that every room keeps training runs")
    if value and spec.test_per_room:
        raise InputError(f"{where}.validation = {value}: the test split is the held-out training runs; "
                         "set test_per_room = 0 (no test set is generated)")
    return value


def validation_splits(train: Split, k: int) -> tuple[Split, Split]:
    """(fitted, held out): each room's training sets without, and then only, its last ``k``.

    For tuning studies: the held-out training runs take the place of the test sets, so a default
    is chosen without looking at any test set.
    """
    position = np.zeros(len(train), dtype=np.int64)
    for label in np.unique(train.labels):
        where = np.flatnonzero(train.labels == label)
        position[where] = np.arange(len(where)) - len(where)  # -k .. -1: the room's last k runs
    held = position >= -k

    def part(mask: np.ndarray) -> Split:
        return Split(labels=train.labels[mask], classes=train.classes, runs=[r for r, m in zip(train.runs, mask) if m])

    return part(~held), part(held)


def room_split(data: Dataset, split: str, unknown_rooms: Sequence[str] = ()) -> Split:
    """The ``split`` sets of a rooms dataset, without the unknown rooms' training sets
    (:func:`gslbench.datasets.source.dataset_split`)."""
    return dataset_split(data, split, unknown_rooms)


def mix_text(spec: DatasetSpec) -> str | None:
    """A mixed training set's corruptions in words (``C_s/C_r/C_t`` each, ``"; "``-joined), or None."""
    if not spec.train_corruption_mix:
        return None
    return "; ".join(f"{c.sonar:g}/{c.rotation_deg:g}°/{c.translation:g}" for c in spec.train_corruption_mix)


def _vals(values: Sequence[float]) -> str:
    """Distinct values as ``a / b`` ("n/a" when none)."""
    distinct = sorted({float(v) for v in values})
    return " / ".join(f"{v:g}" for v in distinct) if distinct else "n/a"


def _corruption_label(c: Corruption) -> str:
    return f"C_s = {c.sonar:g}\nC_r = {c.rotation_deg:g}°\nC_t = {c.translation:g}"


def _per_room(dataset: Dataset, split: str, n_rooms: int) -> np.ndarray:
    """The first image of each room in ``split``, shape (n_rooms, 29, 29)."""
    pick = [np.flatnonzero((dataset.labels == k) & (dataset.split == split))[0] for k in range(n_rooms)]
    return dataset.images[pick]
