"""The building part of ``gslbench perf simulator``: the same kernel on real floor maps.

Measured in the same run as the polygon rooms, the current kernel side by side with the one it
replaced (:mod:`gslbench.benchmark.perf.sector_kernel`, same results bit for bit): exact rays
per CPU second on the largest building (by map area), doors closed and open, on the same
firings (best of 3 per room, the kernels alternating), and the CPU time to generate all 16 + 18
sets per room of the building with the most rooms with each kernel. CPU time, not wall time:
on a shared machine it is the less disturbed measure (pin the command to one core, e.g.
``taskset -c 1``, for "one core"). The maps are read from
``../shared/buildings`` (relative to the current folder, the repository root); without them
the section says so and measures nothing.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from gslbench.datasets.buildings.building import building_folders, load_building
from gslbench.datasets.buildings.generate import generate_buildings
from gslbench.datasets.buildings.simulate import BuildingRoomModel, open_walls
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.benchmark.perf.sector_kernel import sector_ring_ranges
from gslbench.datasets.simulator import generate as room_generate
from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.generate import simulate_run
from gslbench.datasets.simulator.sonar import N_SECTORS, cone_offsets, ring_offsets, ring_ranges
from gslbench.datasets.simulator.spec import DatasetSpec

SHARED_BUILDINGS = Path("..") / "shared" / "buildings"


KERNELS = {"new": ring_ranges, "old": sector_ring_ranges}


def _kernel_rates(building, doors: str, spec: DatasetSpec, runs: int = 2, repeats: int = 3) -> tuple[dict[str, float], int]:
    """Rays per CPU second of each kernel over every room of a building, and the largest edge count."""
    so = spec.sonar
    ring, cone = ring_offsets(so.transducers), cone_offsets(so.beam_deg, so.sub_rays)
    walls = open_walls(building) if doors == "open" else None
    rays = dict.fromkeys(KERNELS, 0)
    seconds = dict.fromkeys(KERNELS, 0.0)
    edges = 0
    for index, room in enumerate(building.rooms):
        model = BuildingRoomModel(building, room, spec.exploration.robot_radius_m, doors, False, so.max_range, walls)
        poses = np.vstack([simulate_run(model, stream_keys(0, 1, index, k), spec.test_corruption, spec).poses_true for k in range(runs)])
        g = model.geometry
        edges = max(edges, len(g.segs))
        args = (poses, ring, cone, g.segs, g.normals, g.seg_vertex, g.verts, np.radians(so.incidence_cutoff_deg), so.min_range, so.max_range, N_SECTORS)
        best = dict.fromkeys(KERNELS, np.inf)
        for _ in range(repeats):
            for name, kernel in KERNELS.items():
                t = time.process_time()
                _, n = kernel(*args)
                best[name] = min(best[name], time.process_time() - t)
        for name in KERNELS:
            seconds[name] += best[name]
            rays[name] += n  # the same rays either way (tests/test_raycast_exact.py)
    return {name: rays[name] / seconds[name] for name in KERNELS}, edges


@contextmanager
def _room_kernel(kernel):
    """Simulate with ``kernel`` as the sonar kernel for the duration (the perf comparison only)."""
    saved = room_generate.ring_ranges
    room_generate.ring_ranges = kernel
    try:
        yield
    finally:
        room_generate.ring_ranges = saved


def print_building_figures(spec: DatasetSpec, root: Path = SHARED_BUILDINGS) -> None:
    """Print the building figures (module docstring)."""
    if not root.is_dir():
        print(f"buildings: {root} not found (run from the repository root with ../shared beside it); not measured")
        return
    buildings = [load_building(f) for f in building_folders(root)]
    largest = max(buildings, key=lambda b: b.map.shape[0] * b.map.shape[1] * b.map.resolution**2)
    area = largest.map.shape[0] * largest.map.shape[1] * largest.map.resolution**2
    for doors in ("closed", "open"):
        rate, edges = _kernel_rates(largest, doors, spec)
        print(f"largest building {largest.name} ({area:.0f} m² map, {len(largest.rooms)} rooms), doors {doors} "
              f"(up to {edges} edges per room): kernel {rate['new'] / 1e6:.1f} M rays/s, "
              f"previous kernel {rate['old'] / 1e6:.1f} M rays/s: x{rate['new'] / rate['old']:.2f}")
    most = max(buildings, key=lambda b: len(b.rooms))
    for doors in ("closed", "open"):
        bspec = BuildingsSpec(str(root), (most.name,), doors, simulation=spec)
        cpu = {}
        for name, kernel in KERNELS.items():
            with _room_kernel(kernel):
                t = time.process_time()
                ds = generate_buildings(bspec)
                cpu[name] = time.process_time() - t
        print(f"building {most.name}, {len(most.rooms)} rooms x {spec.train_per_room} + {spec.test_per_room} sets "
              f"({ds.n_sets} sets, {len(ds.points)} points), doors {doors} (maps read, walls traced, simulated, digitized): "
              f"{cpu['new']:.1f} s CPU, with the previous kernel {cpu['old']:.1f} s CPU")
