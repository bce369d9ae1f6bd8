"""Generate a building dataset: every room of the selected buildings, train and test sets.

Streams are keyed exactly as for the polygon rooms (``(seed, split, class index, set index)``,
:func:`gslbench.datasets.simulator.corruption.stream_keys`), so ``doors = "open"`` and
``"closed"`` give the same trajectories (paired draws: only what the sonar sees differs).
The test sets use ``test_doors`` (default: ``doors``) and the test furniture of
:func:`gslbench.datasets.buildings.furnish.furnished_building`; neither changes a training set.
"""

from __future__ import annotations

from typing import Iterator, Sequence

from gslbench.datasets.buildings.building import Building, BuildingRoom
from gslbench.datasets.buildings.furnish import furnished_building
from gslbench.datasets.buildings.simulate import BuildingRoomModel, open_walls
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.datasets.dataset import Dataset
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.sonar import RoomGeometry
from gslbench.datasets.simulator.generate import SPLIT_IDS, SimulatedRun, dataset_from_runs, run_corruption, simulate_run


def classes(buildings: list[Building]) -> list[tuple[Building, BuildingRoom]]:
    """Every kept room of the buildings, in class order."""
    return [(b, r) for b in buildings for r in b.rooms]


class RoomModels:
    """The room models of a spec's buildings, built once per (class, furniture, doors).

    Parameters
    ----------
    spec : BuildingsSpec
    buildings : list of Building
        The spec's buildings, loaded.
    furnish : sequence of str, optional
        The splits simulated with the test furniture (:func:`simulate_building_sets`).
    """

    def __init__(self, spec: BuildingsSpec, buildings: list[Building], furnish: Sequence[str] | None = None):
        self.spec, self.rooms, self.furnish = spec, classes(buildings), furnish
        self._models: dict[tuple[int, bool, str], BuildingRoomModel] = {}
        self._open: dict[tuple[str, bool], RoomGeometry] = {}  # the walls of doors = "open", per building
        self._furnished: dict[str, Building] = {}

    def furnished(self, split: str) -> bool:
        """Whether ``split``'s sets are simulated with the test furniture."""
        if self.furnish is not None:
            return split in self.furnish
        return split != "train" and self.spec.test_furniture != "none"

    def model(self, c: int, split: str) -> BuildingRoomModel:
        """The model of class ``c`` as ``split``'s sets see it (doors of :meth:`BuildingsSpec.doors_of`)."""
        sim, furnished, doors = self.spec.simulation, self.furnished(split), self.spec.doors_of("train" if split == "train" else "test")
        if (c, furnished, doors) not in self._models:
            building, room = self.rooms[c]
            radius, max_range = sim.exploration.robot_radius_m, sim.sonar.max_range
            if furnished:
                if building.name not in self._furnished:
                    self._furnished[building.name] = furnished_building(
                        building, "drawn" if self.spec.test_furniture == "none" else self.spec.test_furniture, sim.seed, radius,
                        sim.test_furniture_shift_m, sim.test_furniture_remove)
                building = self._furnished[building.name]
            walls = None
            if doors == "open":
                if (building.name, furnished) not in self._open:
                    self._open[(building.name, furnished)] = open_walls(building, furnished)
                walls = self._open[(building.name, furnished)]
            self._models[(c, furnished, doors)] = BuildingRoomModel(building, room, radius, doors, furnished, max_range, walls)
        return self._models[(c, furnished, doors)]


def simulate_building_sets(
    spec: BuildingsSpec, splits: Sequence[str] = ("train", "test"), buildings: list[Building] | None = None,
    furnish: Sequence[str] | None = None,
) -> Iterator[tuple[str, int, SimulatedRun]]:
    """Yield ``(split, class index, SimulatedRun)`` for every set of the spec, in dataset order.

    ``furnish``: the splits simulated with the test furniture (default: the test split unless
    ``spec.test_furniture == "none"``; the ``logs`` source furnishes its training sets too, with
    ``furnished.png``'s furniture). Each split sees the doors of :meth:`BuildingsSpec.doors_of`.
    """
    buildings = spec.load() if buildings is None else buildings
    sim = spec.simulation
    models = RoomModels(spec, buildings, furnish)
    for split in splits:
        if split not in SPLIT_IDS:
            raise InputError(f"split {split!r}: must be one of {', '.join(SPLIT_IDS)}")
        per_room = sim.train_per_room if split == "train" else sim.test_per_room
        for c in range(len(models.rooms)):
            if per_room == 0:
                continue
            model = models.model(c, split)
            for k in range(per_room):
                yield split, c, simulate_run(model, stream_keys(sim.seed, SPLIT_IDS[split], c, k),
                                             run_corruption(sim, split, c, k), sim)


def generate_buildings(spec: BuildingsSpec, splits: Sequence[str] = ("train", "test")) -> Dataset:
    """Every data set of a building spec (deterministic: same spec and files, same arrays)."""
    buildings = spec.load()
    names = [room.name for _, room in classes(buildings)]
    if spec.tour_rooms > 1:
        from gslbench.datasets.buildings.tours import tour_dataset

        return tour_dataset(spec, splits, buildings, names)
    return dataset_from_runs(simulate_building_sets(spec, splits, buildings), names, spec.canonical_json())
