"""The building part of ``gslbench perf simulator``: the same kernel on real floor maps.

Measured in the same run as the polygon rooms: exact rays per second of the compiled kernel on
the largest building (by map area), doors closed and open, and the CPU time to generate all
16 + 18 sets per room of the building with the most rooms. The maps are read from
``../shared/buildings`` (relative to the current folder, the repository root); without them
the section says so and measures nothing.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from gslbench.datasets.buildings.building import building_folders, load_building
from gslbench.datasets.buildings.generate import generate_buildings
from gslbench.datasets.buildings.simulate import BuildingRoomModel, open_walls
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.generate import simulate_run
from gslbench.datasets.simulator.sonar import N_SECTORS, cone_offsets, ring_offsets, ring_ranges
from gslbench.datasets.simulator.spec import DatasetSpec

SHARED_BUILDINGS = Path("..") / "shared" / "buildings"


def _kernel_rate(building, doors: str, spec: DatasetSpec, runs: int = 2) -> tuple[float, int]:
    """Rays per CPU second of the sonar kernel over every room of a building, and the largest edge count."""
    so = spec.sonar
    ring, cone = ring_offsets(so.transducers), cone_offsets(so.beam_deg, so.sub_rays)
    walls = open_walls(building) if doors == "open" else None
    rays = 0
    seconds = 0.0
    edges = 0
    for index, room in enumerate(building.rooms):
        model = BuildingRoomModel(building, room, spec.exploration.robot_radius_m, doors, False, so.max_range, walls)
        poses = np.vstack([simulate_run(model, stream_keys(0, 1, index, k), spec.test_corruption, spec).poses_true for k in range(runs)])
        g = model.geometry
        edges = max(edges, len(g.segs))
        args = (poses, ring, cone, g.segs, g.normals, g.seg_vertex, g.verts, np.radians(so.incidence_cutoff_deg), so.min_range, so.max_range, N_SECTORS)
        t = time.process_time()
        _, n = ring_ranges(*args)
        seconds += time.process_time() - t
        rays += n
    return rays / seconds, edges


def print_building_figures(spec: DatasetSpec, root: Path = SHARED_BUILDINGS) -> None:
    """Print the building figures (module docstring)."""
    if not root.is_dir():
        print(f"buildings: {root} not found (run from the repository root with ../shared beside it); not measured")
        return
    buildings = [load_building(f) for f in building_folders(root)]
    largest = max(buildings, key=lambda b: b.map.shape[0] * b.map.shape[1] * b.map.resolution**2)
    area = largest.map.shape[0] * largest.map.shape[1] * largest.map.resolution**2
    for doors in ("closed", "open"):
        rate, edges = _kernel_rate(largest, doors, spec)
        print(f"largest building {largest.name} ({area:.0f} m² map, {len(largest.rooms)} rooms), doors {doors}: "
              f"compiled kernel {rate / 1e6:.1f} M rays/s (up to {edges} edges per room)")
    most = max(buildings, key=lambda b: len(b.rooms))
    for doors in ("closed", "open"):
        bspec = BuildingsSpec(str(root), (most.name,), doors, simulation=spec)
        cpu, wall = time.process_time(), time.perf_counter()
        ds = generate_buildings(bspec)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        print(f"building {most.name}, {len(most.rooms)} rooms x {spec.train_per_room} + {spec.test_per_room} sets "
              f"({ds.n_sets} sets, {len(ds.points)} points), doors {doors}: {cpu:.1f} s CPU, {wall:.1f} s wall "
              "(maps read, walls traced, simulated, digitized)")
