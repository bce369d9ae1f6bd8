"""Test-time furniture changes: obstacles moved or removed (the paper's open question, §5.3).

Only test sets change; the training sets keep the room file's floor plan.
"""

from __future__ import annotations

import numpy as np

from gslbench.datasets.simulator.geometry import point_segment_distance, points_in_polygon, polygon_edges, segment_intersections
from gslbench.datasets.rooms import Room

#: a moved obstacle keeps at least this gap to walls and to the other obstacles (metres)
MIN_GAP_M = 0.05
#: offsets tried per obstacle before it stays where it was
TRIES = 20


def _clear(candidate: np.ndarray, boundary: np.ndarray, others: list[np.ndarray]) -> bool:
    """True if the polygon lies inside the boundary at least MIN_GAP_M from it and from ``others``."""
    if not np.all(points_in_polygon(candidate, boundary)):
        return False
    edges = polygon_edges(candidate)
    for other in [boundary, *others]:
        other_edges = polygon_edges(other)
        if np.any(segment_intersections(edges, other_edges)[0]):
            return False
        gap = min(point_segment_distance(candidate, other_edges).min(), point_segment_distance(other, edges).min())
        if gap < MIN_GAP_M:
            return False
        if other is not boundary and (points_in_polygon(candidate[:1], other)[0] or points_in_polygon(other[:1], candidate)[0]):
            return False
    return True


def change_furniture(room: Room, shift_m: float, remove_p: float, rng: np.random.Generator) -> Room:
    """A copy of ``room`` with each obstacle removed with probability ``remove_p``, else moved.

    A moved obstacle is translated by an offset drawn uniformly in the disc of radius
    ``shift_m``; an offset that would take it outside the walls or within ``MIN_GAP_M`` of a
    wall or another obstacle is redrawn (up to ``TRIES`` times, then the obstacle stays put).
    Obstacles are processed in file order, each against the walls and the already placed ones.
    """
    kept = [o for o in room.obstacles if not rng.random() < remove_p] if remove_p > 0 else list(room.obstacles)
    placed: list[np.ndarray] = []
    for k, obstacle in enumerate(kept):
        chosen = obstacle
        if shift_m > 0:
            for _ in range(TRIES):
                r, a = shift_m * np.sqrt(rng.random()), 2 * np.pi * rng.random()
                candidate = obstacle + r * np.array([np.cos(a), np.sin(a)])
                if _clear(candidate, room.boundary, placed + kept[k + 1 :]):
                    chosen = candidate
                    break
        placed.append(chosen)
    return room.with_obstacles(placed)
