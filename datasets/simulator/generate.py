"""Generate a :class:`~gslbench.datasets.dataset.Dataset` from a :class:`~gslbench.datasets.simulator.spec.DatasetSpec`.

Every data set is a pure function of (spec, split, room, set index): its random streams are
keyed by ``(spec.seed, split id, room index, set index)`` (:func:`gslbench.datasets.simulator.corruption.stream_keys`),
so changing only the test corruption keeps every training set and every random choice of the
test trajectories (paired draws). Sets are ordered train first, then test, room by room.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from gslbench.datasets.characters import IMAGE_SHAPE, room_character
from gslbench.datasets.simulator.corruption import FURNITURE, SONAR, stream_keys
from gslbench.datasets.simulator.cspace import FreeSpace, free_space
from gslbench.datasets.dataset import Dataset, content_checksum
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.furniture import change_furniture
from gslbench.datasets.simulator.robot import MAX_FIRINGS, ROTATION_ERROR_MODES, explore
from gslbench.datasets.rooms import Room, load_rooms
from gslbench.datasets.simulator.sonar import N_SECTORS, RoomGeometry, cone_offsets, map_points, ring_offsets, ring_ranges, sensor_faults
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec, LaserSpec

#: split name -> the split id that keys its random streams
SPLIT_IDS = {"train": 0, "test": 1}


@dataclass(frozen=True)
class SimulatedRun:
    """Everything the simulator knows about one data set (the truth included).

    Attributes
    ----------
    poses_true, poses_dr : ndarray of shape (n_firings, 3)
    points : ndarray of shape (n_points, 2)
        Mapped points (dead-reckoned poses, sensed ranges).
    points_true : ndarray of shape (n_points, 2)
        The same echoes mapped without corruption (actual poses, true ranges).
    point_pose : ndarray of shape (n_points,)
        Firing of each point.
    sensed, calc : ndarray of shape (n_points,)
        R_sens and R_calc of each point.
    transducer : ndarray of shape (n_points,)
    sw_firing : int
        Firing that ended the south-west leg.
    room : Room
        The floor plan the run was simulated in (test furniture changes included).
    rays : int
        Rays cast by the sonar model.
    """

    poses_true: np.ndarray
    poses_dr: np.ndarray
    points: np.ndarray
    points_true: np.ndarray
    point_pose: np.ndarray
    sensed: np.ndarray
    calc: np.ndarray
    transducer: np.ndarray
    sw_firing: int
    room: Room
    rays: int


class RoomModel:
    """A room prepared for simulation: kernel geometry and the robot's planning grid."""

    def __init__(self, room: Room, radius: float):
        self.room = room
        self.geometry = RoomGeometry.from_polygons(room.polygons())
        self.space: FreeSpace = free_space(self.geometry.segs, radius)
        if len(self.space.cells) == 0:
            raise InputError(
                f"{room.source}: boundary: no free space for a robot of radius {radius:g} m; "
                "make the room larger or the furniture sparser"
            )


#: most room models :func:`room_model` keeps (a run's rooms, times the robot radii it uses)
MODEL_CACHE_SIZE = 64
_MODELS: dict[tuple[str, float], RoomModel] = {}


def room_model(room: Room, radius: float) -> RoomModel:
    """The room's model for a robot of ``radius``, built once per process.

    A model is a pure function of the room (its name, source, boundary, obstacles and walls) and
    the radius, and a run generates many datasets of the same rooms (one per seed and test
    condition), so each process keeps the last :data:`MODEL_CACHE_SIZE` models it built.
    """
    parts = {"name": np.array(room.name), "source": np.array(room.source), "boundary": room.boundary,
             **{f"obstacle {i}": o for i, o in enumerate(room.obstacles)}, **{f"wall {i}": w for i, w in enumerate(room.walls)}}
    key = (content_checksum(parts), float(radius))
    model = _MODELS.get(key)
    if model is None:
        model = RoomModel(room, radius)
        while len(_MODELS) >= MODEL_CACHE_SIZE:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = model
    return model


def simulate_run(model: RoomModel, keys: np.ndarray, corruption: Corruption, spec: DatasetSpec) -> SimulatedRun:
    """Simulate one data set: explore, fire the ring, corrupt and map (paper §2.2, §4.1).

    Parameters
    ----------
    model : RoomModel
    keys : ndarray of shape (N_STREAMS,), uint64
        The set's random streams.
    corruption : Corruption
        C_s, C_r, C_t of the set's split.
    spec : DatasetSpec
        Sonar ring, exploration and start heading error.
    """
    ex, so, sp, g = spec.exploration, spec.sonar, model.space, model.geometry
    try:
        poses_true, poses_dr, sw = explore(
            sp.free, sp.cells, sp.x0, sp.y0, sp.cell, keys, ex.waypoints, ex.min_leg_m, ex.fire_every_m,
            np.radians(corruption.rotation_deg), corruption.translation, np.radians(spec.start_heading_error_deg),
            ROTATION_ERROR_MODES[spec.rotation_error],
        )
    except ValueError as exc:
        if "MAX_FIRINGS" not in str(exc):
            raise
        raise InputError(f"{model.room.source}: exploration exceeded {MAX_FIRINGS} firings in one data set; "
                         "lower [dataset.exploration].waypoints or raise fire_every_m") from None
    if spec.sensor == "laser":
        ring, ranges, rays = laser_ranges(poses_true, spec.laser, g)
    else:
        ring = ring_offsets(so.transducers)
        ranges, rays = ring_ranges(
            poses_true, ring, cone_offsets(so.beam_deg, so.sub_rays), g.segs, g.normals, g.seg_vertex, g.verts,
            np.radians(so.incidence_cutoff_deg), so.min_range, so.max_range, N_SECTORS,
        )
        if so.dropout_rate > 0 or so.false_echo_rate > 0:
            ranges = sensor_faults(ranges, so.dropout_rate, so.false_echo_rate, keys[SONAR], so.min_range, so.max_range)
    points, points_true, point_pose, sensed, calc, transducer = map_points(
        ranges, poses_true, poses_dr, ring, corruption.sonar, keys[SONAR]
    )
    return SimulatedRun(poses_true, poses_dr, points, points_true, point_pose, sensed, calc, transducer, int(sw), model.room, int(rays))


def laser_bearings(laser: LaserSpec) -> np.ndarray:
    """Beam bearings of a :class:`LaserSpec` relative to the heading, wrapped to [0, 2 pi) (the ring's convention)."""
    step = np.radians(laser.fov_deg) / laser.beams
    return np.mod(-laser.beams * step / 2 + step * np.arange(laser.beams), 2 * np.pi)


def laser_ranges(poses: np.ndarray, laser: LaserSpec, g: RoomGeometry) -> tuple[np.ndarray, np.ndarray, int]:
    """The laser's bearings, true ranges (NaN: no return in range) and rays cast at every pose.

    The sonar kernel with one ray per beam, no incidence cut-off (90 degrees) and no cone (so no
    corner echo): the nearest surface along each beam (:class:`~gslbench.datasets.simulator.spec.LaserSpec`).
    """
    ring = laser_bearings(laser)
    ranges, rays = ring_ranges(poses, ring, np.zeros(1), g.segs, g.normals, g.seg_vertex, g.verts, np.radians(90.0),
                               laser.min_range, laser.max_range, N_SECTORS)
    return ring, ranges, int(rays)


def _test_model(base: RoomModel, keys: np.ndarray, spec: DatasetSpec) -> RoomModel:
    """The room model of one test set, with its furniture moved/removed when the spec asks."""
    if spec.test_furniture_shift_m == 0 and spec.test_furniture_remove == 0:
        return base
    rng = np.random.default_rng(keys[FURNITURE])
    room = change_furniture(base.room, spec.test_furniture_shift_m, spec.test_furniture_remove, rng)
    return RoomModel(room, spec.exploration.robot_radius_m)


#: the last word of the seed of a training run's draw from a mixed training set (a stream of its own)
MIX_DRAW = 0x6D6978  # "mix"


def run_corruption(spec: DatasetSpec, split: str, room: int, index: int) -> Corruption:
    """The corruption of one run: the split's, or (a training run of a mixed training set) one of
    ``spec.train_corruption_mix``, uniformly, drawn from ``SeedSequence([seed, split, room, index,
    MIX_DRAW])``: independent of every other draw of the run, so the other runs do not change."""
    if split != "train":
        return spec.test_corruption
    if not spec.train_corruption_mix:
        return spec.train_corruption
    draw = np.random.default_rng(np.random.SeedSequence([spec.seed, SPLIT_IDS[split], room, index, MIX_DRAW]))
    return spec.train_corruption_mix[int(draw.integers(len(spec.train_corruption_mix)))]


def simulate_sets(spec: DatasetSpec, splits: Sequence[str] = ("train", "test"), rooms: list[Room] | None = None):
    """Yield ``(split, room index, set index, SimulatedRun)`` for every set of the spec, in dataset order.

    ``rooms`` is the spec's room set if already loaded.
    """
    rooms = load_rooms(spec.rooms) if rooms is None else rooms
    models = [room_model(r, spec.exploration.robot_radius_m) for r in rooms]
    for split in splits:
        if split not in SPLIT_IDS:
            raise InputError(f"split {split!r}: must be one of {', '.join(SPLIT_IDS)}")
        per_room = spec.train_per_room if split == "train" else spec.test_per_room
        for r, model in enumerate(models):
            for k in range(per_room):
                keys = stream_keys(spec.seed, SPLIT_IDS[split], r, k)
                m = _test_model(model, keys, spec) if split == "test" else model
                yield split, r, k, simulate_run(m, keys, run_corruption(spec, split, r, k), spec)


def generate(spec: DatasetSpec, splits: Sequence[str] = ("train", "test")) -> Dataset:
    """Generate every data set of a spec (deterministic: same spec, same arrays).

    Parameters
    ----------
    spec : DatasetSpec
    splits : sequence of {"train", "test"}
        The splits to generate (both by default); a split's sets do not depend on the other's.

    Returns
    -------
    Dataset
        Flat arrays in the npz exchange format, train sets first.
    """
    rooms = load_rooms(spec.rooms)
    return dataset_from_runs(
        ((split, r, run) for split, r, _, run in simulate_sets(spec, splits, rooms)), [r.name for r in rooms], spec.canonical_json()
    )


def dataset_from_runs(runs: Iterable[tuple[str, int, SimulatedRun]], class_names: Sequence[str], spec_json: str) -> Dataset:
    """Flatten simulated runs into a :class:`Dataset` (the npz exchange format).

    Parameters
    ----------
    runs : iterable of (split, class index, SimulatedRun)
        In dataset order.
    class_names : sequence of str
        The class (room) names, in label order.
    spec_json : str
        The generating spec's canonical JSON.
    """
    pts, pts_true, pp, pt, pd, labels, split_names, images = [], [], [], [], [], [], [], []
    n_pts = n_poses = 0
    offsets, pose_offsets = [0], [0]
    for split, r, run in runs:
        pts.append(run.points)
        pts_true.append(run.points_true)
        pp.append(run.point_pose + n_poses)
        pt.append(run.poses_true)
        pd.append(run.poses_dr)
        n_pts += len(run.points)
        n_poses += len(run.poses_true)
        offsets.append(n_pts)
        pose_offsets.append(n_poses)
        labels.append(r)
        split_names.append(split)
        images.append(room_character(run.points)[0])
    return Dataset(
        points=np.vstack(pts) if pts else np.empty((0, 2)),
        offsets=np.array(offsets, dtype=np.int64),
        point_pose=np.concatenate(pp).astype(np.int64) if pp else np.empty(0, dtype=np.int64),
        poses_true=np.vstack(pt) if pt else np.empty((0, 3)),
        poses_dr=np.vstack(pd) if pd else np.empty((0, 3)),
        pose_offsets=np.array(pose_offsets, dtype=np.int64),
        labels=np.array(labels, dtype=np.int64),
        split=np.array(split_names, dtype="U5"),
        rooms=np.array(list(class_names), dtype=str),
        images=np.array(images, dtype=np.uint8).reshape(-1, *IMAGE_SHAPE),
        spec_json=spec_json,
        points_true=np.vstack(pts_true) if pts_true else np.empty((0, 2)),
    )
