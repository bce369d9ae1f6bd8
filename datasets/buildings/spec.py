"""The spec of one building classification: which buildings, doors, furniture, and the simulation.

A :class:`BuildingsSpec` is one dataset: the rooms of its buildings (``select``, in the given
order, or every building of the folder by name) are its classes. The simulation keys
(sets per room, corruption, sonar, exploration, start heading error, seed) are those of the
room simulator and mean the same (:class:`~gslbench.datasets.simulator.spec.DatasetSpec`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from gslbench.datasets.buildings.building import MIN_ROOM_AREA_M2, building_folders, load_building, Building
from gslbench.datasets.buildings.maps import is_map_file_name
from gslbench.datasets.characters import SPACE_HEIGHT_M, SPACE_WIDTH_M
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.spec import DatasetSpec

#: what the sonar sees (gslbench.datasets.buildings.simulate)
DOORS = ("closed", "open")
TEST_FURNITURE = ("none", "drawn", "generated")
#: [dataset] keys of this spec; the simulation keys go to DatasetSpec
BUILDING_KEYS = ("buildings", "select", "doors", "test_doors", "test_furniture", "min_room_area_m2", "problem_space_m",
                 "map", "rooms_from", "segmentation", "tour_rooms")
#: the longest tour (rooms) a dataset may ask for (issue 23)
MAX_TOUR_ROOMS = 10
#: the room simulator's furniture axes: they move or remove the test sets' furniture (gslbench.datasets.buildings.furnish)
FURNITURE_KEYS = ("test_furniture_shift_m", "test_furniture_remove")
#: where the rooms come from: the folder's hand-drawn rooms.png, or an automatic segmentation (issue 24)
ROOMS_FROM = ("rooms.png", "segmentation")
SIMULATION_KEYS = (
    "train_per_room", "test_per_room", "train_corruption", "train_corruption_mix", "test_corruption", "start_heading_error_deg",
    "sonar", "exploration", "seed", "sensor", "laser", *FURNITURE_KEYS,
)


@dataclass(frozen=True)
class BuildingsSpec:
    """Everything that determines one building dataset.

    Attributes
    ----------
    buildings : str
        A folder of building folders, or one building folder (resolved path).
    select : tuple of str
        Building folder names, in class order; empty = every building, by name.
    doors : {"closed", "open"}
        Closed: the sonar sees the room outlines of ``rooms.png``; open: the occupancy map,
        through doorways (:mod:`gslbench.datasets.buildings.simulate`).
    test_furniture : {"none", "drawn", "generated"}
        ``"drawn"``: test sets are simulated with ``furnished.png``'s furniture, training sets
        never see it (the paper's §5.3 question on real furniture); ``"generated"``: with
        furniture placed against the walls of each room by a seeded rule, for maps without
        ``furnished.png`` (:mod:`gslbench.datasets.buildings.furnish`). The simulation's
        ``test_furniture_shift_m`` and ``test_furniture_remove`` move and remove it.
    min_room_area_m2 : float
        Smaller near-white regions are not rooms.
    problem_space_m : tuple of float
        Rooms wider or longer than this are left out and listed (paper §4: 16 m x 12.7 m).
    simulation : DatasetSpec
        Sets per room, corruption, sonar, exploration, start heading error and seed.
    map : str or None
        The map yaml of every building folder (default: ``map.yaml`` or the folder's only yaml).
    rooms_from : {"rooms.png", "segmentation"}
        ``"segmentation"``: rooms from :func:`gslbench.datasets.buildings.segment.segment` of the
        occupancy map (method ``segmentation``, reference defaults), not from ``rooms.png``.
    segmentation : str
        The segmentation method (:data:`gslbench.datasets.buildings.segment.METHODS`).
    test_doors : {"closed", "open"} or None
        What the sonar sees in the test sets (None: :attr:`doors`, which the training sets use).
    tour_rooms : int
        Rooms per tour (issue 23, :mod:`gslbench.datasets.buildings.tours`): each test set is the
        last room of a walk through this many rooms along the building's doors; 1: single rooms.
    """

    buildings: str
    select: tuple[str, ...] = ()
    doors: str = "closed"
    test_furniture: str = "none"
    min_room_area_m2: float = MIN_ROOM_AREA_M2
    problem_space_m: tuple[float, float] = (SPACE_WIDTH_M, SPACE_HEIGHT_M)
    simulation: DatasetSpec = field(default_factory=DatasetSpec)
    map: str | None = None
    rooms_from: str = "rooms.png"
    segmentation: str = "morphological"
    test_doors: str | None = None
    tour_rooms: int = 1

    def doors_of(self, split: str) -> str:
        """The door setting of a split's sets: :attr:`test_doors` for the test split when set, else :attr:`doors`."""
        return self.test_doors if split == "test" and self.test_doors is not None else self.doors

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data; the folder path is left out (buildings enter :meth:`key` by content)."""
        sim = self.simulation.to_dict()
        sim.pop("rooms")
        for name in FURNITURE_KEYS:  # at 0 (no change) left out, so the data keys of existing configs do not change
            if sim[name] == 0:
                sim.pop(name)
        out = {
            "source": "buildings", "select": list(self.select), "doors": self.doors, "test_furniture": self.test_furniture,
            "min_room_area_m2": self.min_room_area_m2, "problem_space_m": list(self.problem_space_m), "simulation": sim,
        }
        # the keys of issue 24 only when set, so the data keys of existing configs do not change
        if self.map is not None:
            out["map"] = self.map
        if self.test_doors is not None:
            out["test_doors"] = self.test_doors
        if self.rooms_from != "rooms.png":
            out["rooms_from"] = self.rooms_from
            out["segmentation"] = self.segmentation
        if self.tour_rooms != 1:  # issue 23, only when set
            out["tour_rooms"] = self.tour_rooms
        return out

    def canonical_json(self) -> str:
        """Order-independent JSON text of the spec."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def load(self) -> list[Building]:
        """The selected buildings, loaded (class order)."""
        return [self._load_one(f) for f in building_folders(self.buildings, self.select)]

    def _load_one(self, folder: Path) -> Building:
        radius = self.simulation.exploration.robot_radius_m
        if self.rooms_from == "segmentation":
            from gslbench.datasets.buildings.segment import segmented_rooms_image

            image = segmented_rooms_image(folder, self.segmentation, self.map)
            return load_building(folder, self.min_room_area_m2, self.problem_space_m, radius, self.map, image)
        return load_building(folder, self.min_room_area_m2, self.problem_space_m, radius, self.map)

    def key(self, buildings: list[Building] | None = None) -> str:
        """16 hex digits of the canonical JSON and of the buildings' names and file contents."""
        text = self.canonical_json() + "".join(f"{b.name}:{b.digest};" for b in (buildings or self.load()))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def replace(self, **changes: Any) -> "BuildingsSpec":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any], where: str = "[dataset]") -> "BuildingsSpec":
        """Build and validate a spec from a ``[dataset]`` table (``source`` and ``seeds`` ignored).

        ``buildings`` must already be a resolved path.

        Raises
        ------
        InputError
            One line naming ``where``, the key and the allowed values.
        """
        table = {k: v for k, v in table.items() if k not in ("source", "seeds", "per_building")}
        unknown = sorted(set(table) - set(BUILDING_KEYS) - set(SIMULATION_KEYS))
        if unknown:
            raise InputError(f"{where}: unknown key {unknown[0]!r} for source = \"buildings\"; allowed keys: "
                             f"{', '.join(sorted((*BUILDING_KEYS, *SIMULATION_KEYS, 'per_building', 'seeds', 'source')))}")
        if "buildings" not in table or not isinstance(table["buildings"], str) or not table["buildings"]:
            raise InputError(f"{where}.buildings: missing; give a folder of building folders (ROS map layout) or one building folder")
        select = table.get("select", [])
        if not isinstance(select, list) or not all(isinstance(s, str) and s for s in select) or len(set(select)) != len(select):
            raise InputError(f"{where}.select = {select!r}: must be a list of distinct building folder names")
        doors = _one_of(table, "doors", DOORS, where)
        test_doors = _one_of({"test_doors": doors, **table}, "test_doors", DOORS, where)
        furniture = _one_of(table, "test_furniture", TEST_FURNITURE, where)
        area = table.get("min_room_area_m2", MIN_ROOM_AREA_M2)
        if isinstance(area, bool) or not isinstance(area, (int, float)) or not 0 < area <= SPACE_WIDTH_M * SPACE_HEIGHT_M:
            raise InputError(f"{where}.min_room_area_m2 = {area!r}: must be a number in (0, {SPACE_WIDTH_M * SPACE_HEIGHT_M:g}]")
        space = table.get("problem_space_m", [SPACE_WIDTH_M, SPACE_HEIGHT_M])
        if (
            not isinstance(space, list) or len(space) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v <= 100 for v in space)
        ):
            raise InputError(f"{where}.problem_space_m = {space!r}: must be [width, height] in metres, each in (0, 100]")
        simulation = DatasetSpec.from_mapping({k: v for k, v in table.items() if k in SIMULATION_KEYS}, where)
        for name in FURNITURE_KEYS:
            if furniture == "none" and getattr(simulation, name) != 0:
                raise InputError(f"{where}.{name} = {table[name]!r}: moves or removes test furniture, but test_furniture = \"none\"; "
                                 "set test_furniture = \"drawn\" (furnished.png) or \"generated\", or remove the key")
        map_name = table.get("map")
        if map_name is not None and not is_map_file_name(map_name):
            raise InputError(f"{where}.map = {map_name!r}: must be the file name of a map yaml in each building folder, e.g. \"map.yaml\"")
        rooms_from = _one_of(table, "rooms_from", ROOMS_FROM, where)
        from gslbench.datasets.buildings.segment import METHODS

        method = _one_of(table, "segmentation", METHODS, where)
        tour = table.get("tour_rooms", 1)
        if isinstance(tour, bool) or not isinstance(tour, int) or not 1 <= tour <= MAX_TOUR_ROOMS:
            raise InputError(f"{where}.tour_rooms = {tour!r}: must be an integer in [1, {MAX_TOUR_ROOMS}] (rooms per tour; 1: "
                             "single rooms), or a list of them")
        return cls(table["buildings"], tuple(select), doors, furniture, float(area), (float(space[0]), float(space[1])), simulation,
                   map_name, rooms_from, method, None if test_doors == doors else test_doors, tour)


def _one_of(table: Mapping[str, Any], key: str, allowed: tuple[str, ...], where: str) -> str:
    """``table[key]`` (default: the first allowed value), refused in one line unless allowed."""
    value = table.get(key, allowed[0])
    if value not in allowed:
        raise InputError(f"{where}.{key} = {value!r}: must be one of {', '.join(repr(a) for a in allowed)}")
    return value
