"""The ``buildings`` data source: room characters simulated on real floor maps (issue 13).

``[dataset]`` keys (besides ``source = "buildings"``, ``seed``/``seeds``):

* ``buildings = PATH``: a folder of building folders, or one building folder (relative to the
  config file, like ``rooms``); ``select = [...]`` picks buildings by folder name;
* ``per_building = true`` (default): one classification per building, whose classes are its
  rooms ``building/room-NN``; ``false`` pools every selected building into one;
* ``doors = "closed" | "open"``, or a list of both (one dataset per value);
* ``test_doors = "closed" | "open"`` (default: ``doors``), or a list of both: the test sets'
  doors, the training sets keep ``doors`` (one dataset per pair of values: trained with doors
  closed, tested open, and the reverse);
* ``tour_rooms = k`` (default 1), or a list (one dataset each): each test set is the last room
  of a tour through k rooms along the building's doors (:mod:`.tours`, issue 23);
* ``test_furniture = "none" | "drawn" | "generated"``, or a list (one dataset each; training
  never sees the furniture either way; ``"generated"``: :mod:`.furnish`'s furniture against the
  walls, for maps without ``furnished.png``); the robustness axis ``furniture_drawn = [1]``
  instead re-tests each trained model on furnished test sets (one training for both);
* ``test_furniture_shift_m``, ``test_furniture_remove``: the test furniture moved and removed
  (:mod:`.furnish`; refused with ``test_furniture = "none"``), also the robustness axes
  ``furniture_shift_m`` and ``furniture_remove``;
* ``min_room_area_m2``, ``problem_space_m`` (:mod:`.building`), and the room simulator's
  keys: ``train_per_room``, ``test_per_room``, ``train_corruption``, ``test_corruption``,
  ``start_heading_error_deg``, ``sonar``, ``exploration``.

One source instance is one dataset at one seed; :meth:`BuildingsSource.parts` splits a
configured source into its datasets (per building, door setting and test furniture).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Mapping

import numpy as np

from gslbench.datasets.buildings.building import building_folders
from gslbench.datasets.buildings.spec import (BUILDING_KEYS, DOORS, FURNITURE_KEYS, MAX_TOUR_ROOMS, SIMULATION_KEYS, TEST_FURNITURE,
                                             BuildingsSpec)
from gslbench.datasets.dataset import Dataset
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.spec import SONAR_FAULTS
from gslbench.datasets.simulator.source import mix_text
from gslbench.datasets.source import DataSource, SimulationWork

if TYPE_CHECKING:
    from gslbench.datasets.floor_plan import OccupancyMap

#: robustness axes of this source (corruption axes change the test corruption)
CORRUPTION = ("sonar", "rotation_deg", "translation")
#: the furniture axes that set a simulation field of the test sets
FURNITURE_AXES = {"furniture_shift_m": "test_furniture_shift_m", "furniture_remove": "test_furniture_remove"}
AXES = (*CORRUPTION, "start_heading_error_deg", "furniture_drawn", *FURNITURE_AXES, *SONAR_FAULTS)

_keys: dict[str, str] = {}
#: (folder, select, min area, problem space) -> rooms, widest diagonal (m), building names
_rooms_seen: dict[tuple, tuple[int, float, str]] = {}


@dataclass(frozen=True)
class BuildingsSource(DataSource):
    """Simulated runs in the rooms of real buildings (module docstring).

    Attributes
    ----------
    spec : BuildingsSpec
        One dataset (for a configured source before :meth:`parts`: its first door setting).
    per_building : bool
    doors : tuple of str
        The door settings of the configured source (one dataset each).
    furniture : tuple of str
        Its test furniture settings (one dataset each).
    test_doors : tuple of str or None
        Its test door settings (one dataset each with every door setting; None: the same as ``doors``).
    tour_rooms : tuple of int
        Its rooms per tour (one dataset each; issue 23).
    """

    name: ClassVar[str] = "buildings"
    keys: ClassVar[tuple[str, ...]] = (*BUILDING_KEYS, "per_building", *[k for k in SIMULATION_KEYS if k != "seed"])
    axes: ClassVar[tuple[str, ...]] = AXES
    columns: ClassVar[dict[str, str]] = {
        "building": "TEXT", "doors": "TEXT", "test_doors": "TEXT", "test_furniture": "TEXT", "tour_rooms": "INTEGER",
        "train_sonar": "REAL", "train_rotation_deg": "REAL", "train_translation": "REAL", "train_corruption_mix": "TEXT",
    }
    class_noun: ClassVar[str] = "room"
    furniture_changes: ClassVar[str] = (
        "The models are trained on the unfurnished rooms; the test sets come from the same rooms with their test "
        "furniture (drawn in furnished.png, or generated against the walls) changed: each object (a connected piece "
        "of it) moved by a random offset of up to d metres (kept on its room's floor and clear of the other "
        "objects), or removed with probability p, once per building (docs/reference/building-map.md, test furniture).")
    given_images: ClassVar[bool] = False

    spec: BuildingsSpec
    per_building: bool = True
    doors: tuple[str, ...] = ("closed",)
    furniture: tuple[str, ...] = ("none",)
    test_doors: tuple[str | None, ...] = (None,)
    tour_rooms: tuple[int, ...] = (1,)

    # ------------------------------------------------------------------ config
    @classmethod
    def from_table(cls, table: Mapping[str, Any], config_dir: Path, where: str) -> "BuildingsSource":
        """Validate the keys; ``buildings`` is resolved against ``config_dir`` and must exist."""
        table = dict(table)
        raw = table.get("buildings")
        if not isinstance(raw, str) or not raw:
            raise InputError(f"{where}.buildings: missing; give a folder of building folders (map.yaml, rooms.png) or one building folder")
        folder = Path(raw).expanduser()
        if not folder.is_absolute():
            folder = (config_dir / folder).resolve()
        if not folder.is_dir():
            raise InputError(f"{where}.buildings = {raw!r}: no such folder ({folder}); give a folder of building folders "
                             "(relative to the config file), e.g. the shared maps in ../shared/buildings")
        table["buildings"] = str(folder)
        per_building = table.pop("per_building", True)
        if not isinstance(per_building, bool):
            raise InputError(f"{where}.per_building = {per_building!r}: must be true or false")
        doors = table.get("doors", "closed")
        doors_list = doors if isinstance(doors, list) else [doors]
        if not doors_list or len(set(map(str, doors_list))) != len(doors_list) or any(d not in DOORS for d in doors_list):
            raise InputError(f"{where}.doors = {doors!r}: must be \"closed\", \"open\" or a list of both")
        table["doors"] = doors_list[0]
        test_doors = table.pop("test_doors", None)
        test_doors_list = [None] if test_doors is None else test_doors if isinstance(test_doors, list) else [test_doors]
        if not test_doors_list or len(set(map(str, test_doors_list))) != len(test_doors_list) or any(
            d is not None and d not in DOORS for d in test_doors_list
        ):
            raise InputError(f"{where}.test_doors = {test_doors!r}: must be \"closed\", \"open\" or a list of both")
        furniture = table.get("test_furniture", "none")
        furniture_list = furniture if isinstance(furniture, list) else [furniture]
        if not furniture_list or len(set(map(str, furniture_list))) != len(furniture_list) or any(
            f not in TEST_FURNITURE for f in furniture_list
        ):
            raise InputError(f"{where}.test_furniture = {furniture!r}: must be one of "
                             f"{', '.join(repr(f) for f in TEST_FURNITURE)} or a list of them")
        # every listed test furniture is validated: a furniture change must fit each
        for f in furniture_list[1:]:
            BuildingsSpec.from_mapping({**table, "test_furniture": f}, where)
        tours = table.pop("tour_rooms", 1)
        tours_list = tours if isinstance(tours, list) else [tours]
        if not tours_list or len(set(map(str, tours_list))) != len(tours_list):
            raise InputError(f"{where}.tour_rooms = {tours!r}: must be an integer in [1, {MAX_TOUR_ROOMS}] or a list of distinct ones")
        for t in tours_list:
            BuildingsSpec.from_mapping({**table, "test_furniture": furniture_list[0], "tour_rooms": t}, where)
        table["tour_rooms"] = tours_list[0]
        first = {"test_furniture": furniture_list[0], **({"test_doors": test_doors_list[0]} if test_doors_list[0] else {})}
        spec = BuildingsSpec.from_mapping({**table, **first}, where)
        try:
            building_folders(spec.buildings, spec.select)
        except InputError as exc:
            raise InputError(f"{where}.{exc}") from None
        return cls(spec, per_building, tuple(doors_list), tuple(furniture_list), tuple(test_doors_list), tuple(tours_list))

    @property
    def seed(self) -> int:
        """The dataset seed."""
        return self.spec.simulation.seed

    def with_seed(self, seed: int) -> "BuildingsSource":
        """The same source at another seed."""
        return dataclasses.replace(self, spec=self.spec.replace(simulation=self.spec.simulation.replace(seed=seed)))

    def parts(self) -> list["BuildingsSource"]:
        """One source per dataset: per door setting, test door setting, test furniture and rooms per
        tour, and per building when ``per_building``."""
        names = [p.name for p in building_folders(self.spec.buildings, self.spec.select)]
        groups = [(n,) for n in names] if self.per_building else [tuple(names)]
        return [
            dataclasses.replace(self, spec=self.spec.replace(select=group, doors=doors, test_furniture=furniture,
                                                             test_doors=None if test in (None, doors) else test, tour_rooms=tour),
                                doors=(doors,), furniture=(furniture,), test_doors=(test,), tour_rooms=(tour,))
            for doors in self.doors for test in self.test_doors for furniture in self.furniture for tour in self.tour_rooms
            for group in groups
        ]

    def to_dict(self) -> dict[str, Any]:
        """The ``[dataset]`` keys (seed left out)."""
        sim = {k: v for k, v in self.spec.simulation.to_dict().items()
               if k in SIMULATION_KEYS and k != "seed" and not (k in FURNITURE_KEYS and v == 0)}
        return {
            "buildings": self.spec.buildings, "select": list(self.spec.select), "per_building": self.per_building,
            "doors": list(self.doors) if len(self.doors) > 1 else self.doors[0],
            "test_furniture": list(self.furniture) if len(self.furniture) > 1 else self.furniture[0],
            **({"test_doors": list(self.test_doors) if len(self.test_doors) > 1 else self.test_doors[0]}
               if self.test_doors != (None,) else {}),
            **({"tour_rooms": list(self.tour_rooms) if len(self.tour_rooms) > 1 else self.tour_rooms[0]}
               if self.tour_rooms != (1,) else {}),
            "min_room_area_m2": self.spec.min_room_area_m2, "problem_space_m": list(self.spec.problem_space_m), **sim,
            **({"map": self.spec.map} if self.spec.map is not None else {}),
            **({"rooms_from": self.spec.rooms_from, "segmentation": self.spec.segmentation}
               if self.spec.rooms_from != "rooms.png" else {}),
        }

    # ------------------------------------------------------------------ identity
    def data_key(self) -> str:
        """The spec's key: its canonical JSON and the building files' contents (memoized)."""
        text = self.spec.canonical_json() + self.spec.buildings
        if text not in _keys:
            _keys[text] = self.spec.key()
        return _keys[text]

    def seed_source(self) -> "BuildingsSource":
        """The same dataset with single rooms: the training sets (and so a model's seed) do not
        depend on the tour length."""
        if self.spec.tour_rooms == 1:
            return self
        return dataclasses.replace(self, spec=self.spec.replace(tour_rooms=1), tour_rooms=(1,))

    def cell_payload(self) -> dict[str, Any]:
        """The spec (without its folder path) and the buildings' content key."""
        return {"dataset": self.spec.to_dict(), "buildings": self.data_key()}

    # ------------------------------------------------------------------ data
    def generate(self) -> Dataset:
        """This dataset's sets (train and test, truth included); the classes are the rooms
        ``building/room-NN``."""
        from gslbench.datasets.buildings.generate import generate_buildings

        return generate_buildings(self.spec)

    def simulation_work(self) -> tuple[SimulationWork, ...]:
        """The rooms of this dataset's building(s) (loaded once per process and building
        selection: a bad map is refused here)."""
        spec = self.spec
        where = (spec.buildings, spec.select, spec.min_room_area_m2, spec.problem_space_m)
        if where not in _rooms_seen:
            buildings = spec.load()
            rooms = [r for b in buildings for r in b.rooms]
            _rooms_seen[where] = (len(rooms), max(float(np.hypot(*r.size_m)) for r in rooms), "+".join(b.name for b in buildings))
        n_rooms, widest, names = _rooms_seen[where]
        sim = spec.simulation  # a tour's earlier rooms are test sets too: at most tour_rooms per test set
        sim = sim.replace(test_per_room=sim.test_per_room * spec.tour_rooms) if spec.tour_rooms > 1 else sim
        return (SimulationWork(sim, n_rooms, widest, f"rooms of {names} up to {widest:.1f} m across"),)

    def at_condition(self, changes: Mapping[str, float]) -> "BuildingsSource":
        """Test sets only, with the axes changed; ``self`` when nothing changes."""
        sim = self.spec.simulation
        corruption = dataclasses.replace(sim.test_corruption, **{a: v for a, v in changes.items() if a in CORRUPTION})
        sonar = dataclasses.replace(sim.sonar, **{a: v for a, v in changes.items() if a in SONAR_FAULTS})
        heading = changes.get("start_heading_error_deg", sim.start_heading_error_deg)
        furniture = self.spec.test_furniture
        moved = {field: changes.get(axis, getattr(sim, field)) for axis, field in FURNITURE_AXES.items()}
        if "furniture_drawn" in changes:  # 1: the dataset's own test furniture (drawn when it has none)
            furniture = ("drawn" if furniture == "none" else furniture) if changes["furniture_drawn"] >= 0.5 else "none"
            if furniture == "none":  # no furniture left to move
                moved = dict.fromkeys(moved, 0.0)
        if furniture == "none" and any(changes.get(axis, 0) != 0 for axis in FURNITURE_AXES):
            axis = next(a for a in FURNITURE_AXES if changes.get(a, 0) != 0)
            raise InputError(f"[robustness] {axis}: moves or removes test furniture, but [dataset] test_furniture = \"none\"; "
                             "set test_furniture = \"drawn\" (furnished.png) or \"generated\", or remove the axis")
        test_only = self.spec.replace(
            test_furniture=furniture,
            simulation=sim.replace(train_per_room=0, test_corruption=corruption, sonar=sonar, start_heading_error_deg=heading,
                                   **moved),
        )
        if test_only == self.spec.replace(simulation=sim.replace(train_per_room=0)):
            return self
        return dataclasses.replace(self, spec=test_only)

    def row_values(self) -> dict[str, Any]:
        """Building(s), doors (training and test), test furniture, corruption and the other axes' values."""
        sim = self.spec.simulation
        train, test = sim.train_corruption, sim.test_corruption
        return {
            "building": "+".join(self.spec.select), "doors": self.spec.doors, "test_doors": self.spec.doors_of("test"),
            "test_furniture": self.spec.test_furniture, "tour_rooms": self.spec.tour_rooms,
            "train_sonar": train.sonar, "train_rotation_deg": train.rotation_deg, "train_translation": train.translation,
            "test_sonar": test.sonar, "test_rotation_deg": test.rotation_deg, "test_translation": test.translation,
            "start_heading_error_deg": sim.start_heading_error_deg,
            "furniture_drawn": 0.0 if self.spec.test_furniture == "none" else 1.0,
            "test_furniture_shift_m": sim.test_furniture_shift_m, "test_furniture_remove": sim.test_furniture_remove,
            "test_dropout_rate": sim.sonar.dropout_rate, "test_false_echo_rate": sim.sonar.false_echo_rate,
            "train_corruption_mix": mix_text(sim),
        }

    def floor_plan(self) -> "OccupancyMap":
        """The occupancy map of this dataset's building(s), rooms labelled by class, for methods that
        know the floor plan (:func:`gslbench.datasets.buildings.floor_plan.buildings_floor_plan`:
        the walls the simulator used at this door setting; unfurnished; rooms that are not classes
        are no start for a particle)."""
        from gslbench.datasets.buildings.floor_plan import buildings_floor_plan

        return buildings_floor_plan(self.spec.load(), self.spec.doors)

    @property
    def withheld(self) -> tuple[str, ...]:
        """No class is withheld."""
        return ()

    # ------------------------------------------------------------------ presentation (gslbench.datasets.presentation)
    @classmethod
    def describe_setting(cls, table: Mapping[str, Any], values: Mapping[str, list[Any]], sizes: str) -> str:
        """The main result's training and test corruption, doors and furniture."""
        def vals(name: str) -> str:
            return " / ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values.get(name, [])) or "n/a"

        tested = f" (test sets: doors {vals('test_doors')})" if "test_doors" in table else ""
        return (f"The main result (condition `test`): rooms of real buildings, trained at C_s = {vals('train_sonar')}, "
                f"C_r = {vals('train_rotation_deg')}°, C_t = {vals('train_translation')}, tested at C_s = {vals('test_sonar')}, "
                f"C_r = {vals('test_rotation_deg')}°, C_t = {vals('test_translation')} ({sizes}); doors {vals('doors')}{tested}, "
                f"test furniture {vals('test_furniture')}. Each building, door setting and test furniture is its own dataset: "
                "the headline and the summary pool them (their \"seeds\" count datasets, their CIs spread over "
                "buildings and conditions); the per-building accuracies are in the buildings section.")
