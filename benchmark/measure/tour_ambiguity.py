"""How far any method could get on a building's tours: the ceiling that lookalike rooms set (issue 23).

A tour's evidence is the rooms' walls (the runs) and the drives between them. With doors closed,
two rooms whose floor outlines match after a translation (*translation lookalikes*: symmetric
Hausdorff distance at most ``tolerance_m`` once their centroids coincide; no rotation, since every
run starts north-up) give the same runs up to the sensor's noise. So when another tour, of
lookalike rooms room by room, joined by the plan's routes (:meth:`~gslbench.datasets.buildings.graph.RoomGraph.routes`),
has every drive's displacement within ``delta_m`` of the true tour's (centroid to centroid, the
same for every pair of corresponding points of translated outlines), nothing in the runs or in
the drives' displacements tells the two apart: the evidence is (almost) equally likely under
both. A classifier that knew all this (the plan, the generator's rule, the noise) could only pick,
among the last rooms of those tours, the one of the largest prior weight; its expected accuracy on
that tour is that weight's share (the prior of a tour: a uniform last room, then each room before
drawn uniformly among the rooms with a route into the next, :mod:`gslbench.datasets.buildings.tours`).

The **ceiling** of a building after k rooms is the mean of that share over its test tours (the
study's own tours: the same rooms, drawn from the same seeds, no simulation needed). It is an
estimate, not a proof: it ignores the drives' path lengths and headings and the sensor's actual
noise (tours within ``delta_m`` may still differ a little in likelihood), and a tour that passes
a room with no lookalike resolves at once. A small ``delta_m`` (a fifth of the test drives'
spread, about 1.2 m per axis at the paper's test condition, measured by hand on office_d) makes it an optimistic ceiling:
alternatives further off are counted as resolved.

Run: ``python -m gslbench.benchmark.measure.tour_ambiguity CONFIG --out DIR`` (a buildings config with
``tour_rooms``, e.g. ``benchmark/configs/studies/tours/tours.toml``); it writes ``ambiguity.md`` and
``ambiguity.csv`` under DIR.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

import numpy as np
from shapely.geometry import Polygon

from gslbench.datasets.buildings.building import Building
from gslbench.datasets.buildings.lookalikes import TOLERANCE_M, close_pairs, floor_outline, translation_distance
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.datasets.buildings.tours import TOUR_SPLIT_ID, WALK, TourPlan
from gslbench.datasets.errors import InputError

#: the displacement tolerances reported (metres)
DELTAS_M = (0.25, 0.5)
#: the outline tolerances reported (metres): the lookalike rule's, and half of it
OUTLINE_TOLERANCES_M = (TOLERANCE_M, TOLERANCE_M / 2)


def translation_lookalikes(outlines: Sequence[Polygon], tolerance_m: float = TOLERANCE_M) -> list[list[int]]:
    """For each room, the rooms (itself first) whose outline matches it after a translation.

    Parameters
    ----------
    outlines : sequence of Polygon
        The rooms' floor outlines, class order.
    tolerance_m : float
        Largest :func:`~gslbench.datasets.buildings.lookalikes.translation_distance`.
    """
    out = [[i] for i in range(len(outlines))]
    for i, j, _ in close_pairs(outlines, tolerance_m, translation_distance):
        out[i].append(j)
        out[j].append(i)
    return out


def tour_share(tour: Sequence[int], look: list[list[int]], before: list[list[int]], positions: np.ndarray, delta_m: float) -> float:
    """The expected accuracy, on one tour, of the best guess among the tours it cannot be told from.

    Parameters
    ----------
    tour : sequence of int
        Its rooms, oldest first (class indices).
    look : list of list of int
        :func:`translation_lookalikes`.
    before : list of list of int
        For each room, the rooms with a route into it (:class:`~gslbench.datasets.buildings.tours.TourPlan`).
    positions : ndarray of shape (n_rooms, 2)
        The rooms' outline centroids.
    delta_m : float
        Largest difference of a drive's displacement (metres).
    """
    routes = [set(b) for b in before]
    # alternatives grown from the oldest room: (weight so far, last room); weight = prior of the walk back
    alive = [(1.0, s) for s in look[tour[0]]]
    for prev, room in zip(tour, tour[1:]):
        true_move = positions[room] - positions[prev]
        grown = []
        for weight, s in alive:
            for t in look[room]:
                if s in routes[t] and np.hypot(*(positions[t] - positions[s] - true_move)) <= delta_m:
                    grown.append((weight / len(before[t]), t))
        alive = grown
    by_last: dict[int, float] = {}
    for weight, t in alive:
        by_last[t] = by_last.get(t, 0.0) + weight
    total = sum(by_last.values())
    return max(by_last.values()) / total if total else 1.0


def building_ceilings(building: Building, spec: BuildingsSpec, seeds: Sequence[int], lengths: Sequence[int],
                      tolerances: Sequence[float], deltas: Sequence[float]) -> dict[tuple[int, float, float], float]:
    """The ceiling of one building (module docstring) per tour length, outline tolerance and drive tolerance.

    The tours are the study's test tours: for each seed, class and test set, the walk back drawn
    as :func:`gslbench.datasets.buildings.tours.tour_dataset` draws it.
    """
    plan = TourPlan([building])
    outlines = [floor_outline(building, room) for room in building.rooms]
    positions = np.array([[o.centroid.x, o.centroid.y] for o in outlines])
    tours = {k: [[*reversed(plan.walk_back(c, k - 1, (seed, TOUR_SPLIT_ID, c, j, WALK))), c]
                 for seed in seeds for c in range(len(building.rooms)) for j in range(spec.simulation.test_per_room)]
             for k in lengths}
    out: dict[tuple[int, float, float], float] = {}
    for tolerance in tolerances:
        look = translation_lookalikes(outlines, tolerance)
        for k in lengths:
            for delta in deltas:
                out[(k, tolerance, delta)] = float(np.mean([tour_share(t, look, plan.before, positions, delta) for t in tours[k]]))
    return out


def _study(config: Path) -> tuple[BuildingsSpec, list[int], list[int]]:
    """The config's buildings spec, seeds and tour lengths, read as ``gslbench run`` reads them."""
    from gslbench.benchmark.harness.config import load_config

    loaded = load_config(config)
    if loaded.source.name != "buildings":
        raise InputError(f"{config}: [dataset] source = {loaded.source.name!r}: must be \"buildings\" (tours live in real buildings)")
    return loaded.source.spec, list(loaded.seeds), sorted(loaded.source.tour_rooms)


def _main(argv: Sequence[str] | None = None) -> int:
    from gslbench.benchmark.harness.provenance import git_commit
    from gslbench.datasets.safe_io import atomic_write

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("config", type=Path, help="a buildings config with tour_rooms")
    ap.add_argument("--out", required=True, help="folder for ambiguity.md and ambiguity.csv")
    args = ap.parse_args(argv)
    try:
        spec, seeds, lengths = _study(args.config)
    except InputError as exc:
        print(f"tour_ambiguity: error: {exc}", file=sys.stderr)
        return 2
    rows = []
    for building in spec.load():
        rows.append((building.name, building_ceilings(building, spec, seeds, lengths, OUTLINE_TOLERANCES_M, DELTAS_M)))
    csv = ["building,tour_rooms,outline_tolerance_m,delta_m,ceiling"] + [
        f"{name},{k},{t:g},{d:g},{v:.4f}" for name, c in rows for (k, t, d), v in sorted(c.items())]
    head = " | ".join(f"k = {k}" for k in lengths)
    commit = git_commit() or "unknown (not a git checkout)"
    md = ["# Tours: the ceiling that lookalike rooms set\n",
          f"Made at git commit `{commit}`. Config `{args.config}` (its test tours: seeds {', '.join(map(str, seeds))}, {spec.simulation.test_per_room} per room). "
          f"Command: `python -m gslbench.benchmark.measure.tour_ambiguity {args.config} --out {args.out}`. "
          "The rule and its assumptions: the module docstring of `benchmark/measure/tour_ambiguity.py`.\n",
          "Expected accuracy (%) of the best possible guess after k rooms, when tours of translation-lookalike rooms "
          "(outlines within the outline tolerance), joined by the plan's routes and with every drive's displacement "
          "within delta of the true tour's, cannot be told apart:\n"]
    for tolerance in OUTLINE_TOLERANCES_M:
        for delta in DELTAS_M:
            md += [f"\n**outlines within {tolerance:g} m, drives within {delta:g} m**\n", f"| building | {head} |",
                   "|---|" + "---|" * len(lengths)]
            md += [f"| {name} | " + " | ".join(f"{100 * c[(k, tolerance, delta)]:.1f}" for k in lengths) + " |" for name, c in rows]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "ambiguity.csv", lambda f: f.write(("\n".join(csv) + "\n").encode()))
    atomic_write(out / "ambiguity.md", lambda f: f.write(("\n".join(md) + "\n").encode()))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
