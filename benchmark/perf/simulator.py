"""``gslbench perf simulator``: speed of the sonar simulator, measured side by side in one run.

Prints, for every built-in room, exact rays per second (every cone sub-ray and every corner
line-of-sight ray) of the compiled kernel and of the kernel it replaced
(:mod:`gslbench.benchmark.perf.sector_kernel`), on the same firings, best of 3 CPU times, and
beams per second of the current one; the same rays
cast by a plain batched numpy ray x segment caster on the largest room (the ratio is the
point); the numba compile cost (in a subprocess with an empty cache) and the cached load;
and the time to generate the paper's 340 data sets, warm; then the same kernel on the real
building maps (:mod:`gslbench.benchmark.perf.buildings`).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np
from tabulate import tabulate

from gslbench.benchmark.perf.sector_kernel import sector_ring_ranges
from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.generate import RoomModel, generate, simulate_run
from gslbench.datasets.simulator.geometry import signed_area
from gslbench.datasets.rooms import load_rooms
from gslbench.datasets.simulator.sonar import N_SECTORS, cone_offsets, ring_offsets, ring_ranges
from gslbench.datasets.simulator.spec import DatasetSpec

_FIRST_CALL = (
    "import time; t = time.perf_counter(); from gslbench.datasets.simulator.generate import generate; from gslbench.datasets.simulator.spec import DatasetSpec; "
    "generate(DatasetSpec(train_per_room=1, test_per_room=0)); print(time.perf_counter() - t)"
)


def _first_call_seconds(cache_dir: str | None) -> tuple[float, float]:
    """Import + first tiny generate in a fresh interpreter: (CPU seconds, wall seconds).

    ``cache_dir`` is the numba cache folder (None: the package's own ``__pycache__``).
    """
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, float(out.stdout.strip().splitlines()[-1])


def _best_cpu_seconds(fn, repeats: int = 3) -> float:
    """Smallest CPU time of ``repeats`` calls: one core, less disturbed by other load than wall time."""
    best = np.inf
    for _ in range(repeats):
        t = time.process_time()
        fn()
        best = min(best, time.process_time() - t)
    return best


def numpy_caster(origins: np.ndarray, angles: np.ndarray, segs: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Plain batched numpy ray x segment caster: nearest hit distance of each ray (inf if none).

    Parameters
    ----------
    origins : ndarray of shape (n_rays, 2)
    angles : ndarray of shape (n_rays,)
    segs : ndarray of shape (n_segments, 4)
    """
    out = np.empty(len(angles))
    ex, ey = segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]
    for k in range(0, len(angles), chunk):
        o, a = origins[k : k + chunk], angles[k : k + chunk]
        dx, dy = np.cos(a)[:, None], np.sin(a)[:, None]
        wx, wy = segs[None, :, 0] - o[:, 0:1], segs[None, :, 1] - o[:, 1:2]
        den = dx * ey - dy * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wx * ey - wy * ex) / den
            u = (wx * dy - wy * dx) / den
        t = np.where((t > 1e-12) & (u >= 0) & (u <= 1), t, np.inf)
        out[k : k + chunk] = t.min(axis=1)
    return out


def _room_rows(spec: DatasetSpec, runs: int = 20):
    so = spec.sonar
    ring, cone = ring_offsets(so.transducers), cone_offsets(so.beam_deg, so.sub_rays)
    rows, largest = [], None
    for index, room in enumerate(load_rooms("builtin")):
        model = RoomModel(room, spec.exploration.robot_radius_m)
        poses = np.vstack([simulate_run(model, stream_keys(0, 1, index, k), spec.test_corruption, spec).poses_true for k in range(runs)])
        g = model.geometry
        args = (poses, ring, cone, g.segs, g.normals, g.seg_vertex, g.verts, np.radians(so.incidence_cutoff_deg), so.min_range, so.max_range, N_SECTORS)
        _, rays = ring_ranges(*args)
        sec = _best_cpu_seconds(lambda: ring_ranges(*args))
        sector_ring_ranges(*args)  # compiled or loaded before it is timed
        old_sec = _best_cpu_seconds(lambda: sector_ring_ranges(*args))
        area = signed_area(room.boundary)
        rows.append([room.name, f"{area:.0f}", len(g.segs), len(poses), f"{rays / len(poses):.0f}", f"{rays / sec / 1e6:.1f}", f"{rays / old_sec / 1e6:.1f}", f"{len(poses) * so.transducers / sec / 1e6:.2f}"])
        if largest is None or area > largest[0]:
            largest = (area, room.name, poses, g, rays / sec)
    return rows, largest, ring, cone


def main() -> None:
    """Print the simulator's speed figures."""
    spec = DatasetSpec()
    with tempfile.TemporaryDirectory() as empty:
        cold_cpu, cold_wall = _first_call_seconds(empty)
    warm_cpu, warm_wall = _first_call_seconds(None)
    print(f"first call (import + 1 set) in a fresh interpreter: {cold_cpu:.1f} s CPU ({cold_wall:.1f} s wall) "
          f"with an empty numba cache (compile); {warm_cpu:.2f} s CPU ({warm_wall:.2f} s wall) with the on-disk cache")

    rows, (_, name, poses, g, kernel_rate), ring, cone = _room_rows(spec)
    print(tabulate(rows, headers=["room", "m²", "edges", "firings", "rays/firing", "M rays/s", "previous kernel", "M beams/s"], disable_numparse=True))

    # the same sub-rays (no corners, no cutoff: strictly less work) through plain numpy
    origins = np.repeat(poses[:, :2], len(ring) * len(cone), axis=0)
    angles = (poses[:, 2:3] + (ring[:, None] + cone[None, :]).ravel()[None, :]).ravel()
    np_sec = _best_cpu_seconds(lambda: numpy_caster(origins, angles, g.segs), repeats=1)
    np_rate = len(angles) / np_sec
    print(f"largest room {name}: compiled kernel {kernel_rate / 1e6:.1f} M rays/s vs plain batched numpy caster "
          f"{np_rate / 1e6:.1f} M rays/s (sub-rays only): x{kernel_rate / np_rate:.1f}")

    generate(spec.replace(train_per_room=1, test_per_room=1))  # warm: kernels loaded, pages touched
    wall = time.perf_counter()
    cpu = time.process_time()
    ds = generate(spec)
    cpu = time.process_time() - cpu
    wall = time.perf_counter() - wall
    print(f"the paper's {ds.n_sets} data sets ({spec.train_per_room}/{spec.test_per_room} per room, "
          f"{len(ds.poses_true)} firings, {len(ds.points)} points), warm: {cpu:.2f} s CPU, {wall:.2f} s wall")

    from gslbench.benchmark.perf.buildings import print_building_figures

    print_building_figures(spec)
