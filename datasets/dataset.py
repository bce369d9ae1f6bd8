"""The generated dataset, the per-set ``Run`` that methods see, and the npz exchange format."""

from __future__ import annotations

import hashlib
import json
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from gslbench.datasets.errors import InputError


@dataclass(frozen=True)
class Run:
    """One data set as the robot knows it: what a method may use, never the true poses.

    Attributes
    ----------
    points : ndarray of shape (n_points, 2)
        Mapped sonar points in the dead-reckoning frame, before gross shifting, in firing order.
    poses_dr : ndarray of shape (n_firings, 3)
        Dead-reckoned x, y, heading (rad) of every firing; the first is the start pose.
    point_pose : ndarray of shape (n_points,)
        For each point, the row of ``poses_dr`` of the firing that made it.
    tour : Tour or None
        The rooms the robot mapped before this one on its way here, with its odometry between
        them (``[dataset] tour_rooms`` > 1, issue 23); None for a set without a tour. A
        single-room method ignores it.
    """

    points: np.ndarray
    poses_dr: np.ndarray
    point_pose: np.ndarray
    tour: "Tour | None" = None


@dataclass(frozen=True)
class Tour:
    """The earlier rooms of a set's tour, as the robot knows them (issue 23).

    Attributes
    ----------
    runs : tuple of Run
        The runs of the rooms before this set's, oldest first (each without a tour of its own).
    drives : ndarray of shape (len(runs), 4)
        The dead-reckoned drive into each next room: drive ``i`` leaves the end of ``runs[i]`` and
        ends at the start of ``runs[i + 1]`` (the last: of this set). Columns: x, y (metres) and
        heading change (rad) of the next run's start pose in the frame of the last dead-reckoned
        pose of the run before, and the odometer's path length (metres).
    labels : ndarray of shape (len(runs),), int64, or None
        The rooms of ``runs`` in the split's class order, for training sets only (what a robot
        is told while it learns); None for test sets.
    """

    runs: tuple[Run, ...]
    drives: np.ndarray
    labels: np.ndarray | None = None


_ARRAYS = ("points", "offsets", "point_pose", "poses_true", "poses_dr", "pose_offsets", "labels", "split", "rooms", "images")
#: arrays stored only when present (simulation checks; tours, issue 23)
_OPTIONAL = ("points_true", "drive_from", "drives")
#: the npz entry holding the sha256 of every other entry (:func:`content_checksum`)
CHECKSUM = "checksum"


def content_checksum(arrays: dict[str, np.ndarray]) -> str:
    """sha256 of named arrays: each name, dtype, shape and bytes, in name order.

    Any edited value, a dropped or added array, or a changed type gives another checksum.
    """
    digest = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


class DatasetFileError(InputError):
    """A dataset file that cannot be read, or whose checksum does not match; ``cause`` says why."""

    def __init__(self, path: str | Path, cause: str):
        super().__init__(f"{path}: not a readable gslbench dataset file ({cause}); regenerate it with `gslbench generate`")
        self.cause = cause


@dataclass
class Dataset:
    """Every data set of a spec, stored flat as in the npz exchange format of docs/reference/npz.md.

    Attributes
    ----------
    points : ndarray of shape (N, 2), float64
        All mapped points, dead-reckoning frame, before gross shifting.
    offsets : ndarray of shape (n_sets + 1,), int64
        Set i is ``points[offsets[i]:offsets[i + 1]]``.
    point_pose : ndarray of shape (N,), int64
        Global index into the pose arrays of the firing behind each point.
    poses_true, poses_dr : ndarray of shape (M, 3), float64
        Actual and dead-reckoned x, y, heading of every firing.
    pose_offsets : ndarray of shape (n_sets + 1,), int64
        Set i's firings are rows ``pose_offsets[i]:pose_offsets[i + 1]``.
    labels : ndarray of shape (n_sets,), int64
        Room index of each set.
    split : ndarray of shape (n_sets,), str
        ``"train"`` or ``"test"``.
    rooms : ndarray of shape (n_rooms,), str
        Room names, the class order.
    images : ndarray of shape (n_sets, 29, 29), uint8
        Gross-shifted, digitized characters (row 0 = south).
    spec_json : str
        The generating spec as canonical JSON.
    points_true : ndarray of shape (N, 2), float64, optional
        Where each point would be mapped without corruption: the actual pose, the true range
        R_calc on the transducer axis. For simulation checks (the misplacement of the mapped
        points); stored in the npz as an extra array ``points_true`` when present.
    drive_from : ndarray of shape (n_sets,), int64, optional
        Tours (issue 23): the set whose run the robot drove from to start set i (-1: none).
        Test sets drive from sets of split ``"tour"`` (the earlier rooms of their tours, simulated
        for them); training sets from other training sets. Stored in the npz when present.
    drives : ndarray of shape (n_sets, 4), float64, optional
        The dead-reckoned drive into set i from ``drive_from[i]`` (:class:`Tour`; NaN: none).
    tour_rooms : int
        The rooms of a tour, this set's included (1: no tours); :meth:`run` follows
        ``drive_from`` at most ``tour_rooms - 1`` times.
    """

    points: np.ndarray
    offsets: np.ndarray
    point_pose: np.ndarray
    poses_true: np.ndarray
    poses_dr: np.ndarray
    pose_offsets: np.ndarray
    labels: np.ndarray
    split: np.ndarray
    rooms: np.ndarray
    images: np.ndarray
    spec_json: str
    points_true: np.ndarray | None = None
    drive_from: np.ndarray | None = None
    drives: np.ndarray | None = None
    tour_rooms: int = 1

    @property
    def n_sets(self) -> int:
        """Number of data sets (train and test)."""
        return len(self.labels)

    def indices(self, split: str) -> np.ndarray:
        """Indices of the sets of one split (``"train"``, ``"test"``, or ``"tour"``: the earlier rooms of the test tours)."""
        return np.flatnonzero(self.split == split)

    def run(self, i: int, relabel: np.ndarray | None = None) -> Run:
        """Set ``i`` as a :class:`Run` (points, dead-reckoned poses, local point-to-pose index).

        With tours, its :class:`Tour`: ``drive_from`` followed back at most ``tour_rooms - 1``
        times, stopping at a set without a drive or at one already in the tour. ``relabel``
        (class index -> split label; training splits only) gives the tour its rooms' labels.
        """
        run = self._bare_run(i)
        if self.drive_from is None or self.tour_rooms <= 1:
            return run
        chain: list[int] = []
        j = int(self.drive_from[i])
        while j >= 0 and len(chain) < self.tour_rooms - 1 and j != i and j not in chain:
            chain.append(j)
            j = int(self.drive_from[j])
        if not chain:
            return run
        chain.reverse()
        drives = self.drives[[*chain[1:], i]]
        labels = None if relabel is None else relabel[self.labels[chain]]
        return Run(run.points, run.poses_dr, run.point_pose,
                   Tour(tuple(self._bare_run(j) for j in chain), np.array(drives, dtype=np.float64), labels))

    def _bare_run(self, i: int) -> Run:
        p0, p1 = self.offsets[i], self.offsets[i + 1]
        q0, q1 = self.pose_offsets[i], self.pose_offsets[i + 1]
        return Run(
            points=self.points[p0:p1],
            poses_dr=self.poses_dr[q0:q1],
            point_pose=self.point_pose[p0:p1] - q0,
        )

    def runs(self, split: str) -> list[Run]:
        """The runs of one split, in set order."""
        return [self.run(int(i)) for i in self.indices(split)]

    def true_poses(self, i: int) -> np.ndarray:
        """Actual poses of set ``i``'s firings, shape (n_firings, 3). For simulation checks only."""
        return self.poses_true[self.pose_offsets[i] : self.pose_offsets[i + 1]]

    def cloud(self, i: int) -> np.ndarray:
        """Mapped points of set ``i``, shape (n_points, 2)."""
        return self.points[self.offsets[i] : self.offsets[i + 1]]

    # ------------------------------------------------------------------ npz
    def save_npz(self, file: BinaryIO) -> None:
        """Write the npz exchange file (readable with plain numpy, no pickle), with its checksum,
        into an open binary file: files are written by the safe write layer,
        ``gslbench.datasets.safe_io.atomic_write(path, dataset.save_npz)``, never by path here."""
        if isinstance(file, (str, Path)):
            raise TypeError(f"save_npz({file!r}): give an open file; write a path with safe_io.atomic_write(path, dataset.save_npz)")
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        arrays["split"] = arrays["split"].astype("U5")
        arrays["rooms"] = arrays["rooms"].astype(str)
        for name in _OPTIONAL:
            if getattr(self, name) is not None:
                arrays[name] = getattr(self, name)
        if self.tour_rooms != 1:
            arrays["tour_rooms"] = np.array(self.tour_rooms, dtype=np.int64)
        arrays["spec"] = np.array(self.spec_json)
        np.savez_compressed(file, **arrays, **{CHECKSUM: np.array(content_checksum(arrays))})

    @classmethod
    def load_npz(cls, path: str | Path, require_checksum: bool = False) -> "Dataset":
        """Read a file written by :meth:`save_npz`, verifying its checksum.

        Parameters
        ----------
        path : str or Path
        require_checksum : bool
            Refuse a file without a checksum (the dataset cache); exchange files written before
            checksums existed are read without one otherwise.

        Raises
        ------
        DatasetFileError
            The file is unreadable, truncated, lacks an array, or its checksum does not match.
        """
        try:
            with np.load(path, allow_pickle=False) as npz:
                arrays = {name: npz[name] for name in npz.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise DatasetFileError(path, f"{type(exc).__name__}: {exc}") from None
        missing = [name for name in (*_ARRAYS, "spec") if name not in arrays]
        if missing:
            raise DatasetFileError(path, f"no array {missing[0]!r}")
        stored = arrays.pop(CHECKSUM, None)
        if stored is None and require_checksum:
            raise DatasetFileError(path, "no checksum")
        if stored is not None and str(stored) != content_checksum(arrays):
            raise DatasetFileError(path, "checksum mismatch: the file was changed after it was written")
        data = {name: arrays[name] for name in _ARRAYS}
        optional = {name: arrays.get(name) for name in _OPTIONAL}
        n_sets = len(data["labels"])
        tours = [optional[name] is not None for name in ("drive_from", "drives")]
        if any(tours) and not (all(tours) and optional["drive_from"].shape == (n_sets,) and optional["drives"].shape == (n_sets, 4)):
            raise DatasetFileError(path, f"tour arrays drive_from and drives must both be present, shaped ({n_sets},) and ({n_sets}, 4)")
        tour_rooms = int(arrays["tour_rooms"]) if "tour_rooms" in arrays else 1
        return cls(spec_json=str(arrays["spec"]), tour_rooms=tour_rooms, **optional, **data)

    def spec_dict(self) -> dict:
        """The generating spec as a dict."""
        return json.loads(self.spec_json)


def images_dataset(images: np.ndarray, labels: np.ndarray, split: np.ndarray, classes: tuple[str, ...], spec_json: str) -> Dataset:
    """A dataset of given images (the methods' input itself, no runs: every run array empty).

    Parameters
    ----------
    images : ndarray of shape (n_sets, H, W)
    labels : ndarray of shape (n_sets,), int64
        Class index of each image.
    split : ndarray of shape (n_sets,), str
        ``"train"`` or ``"test"`` of each image.
    classes : tuple of str
        The class names, label order.
    spec_json : str
        The generating description as canonical JSON.
    """
    zeros = np.zeros(len(labels) + 1, dtype=np.int64)
    return Dataset(points=np.empty((0, 2)), offsets=zeros, point_pose=np.empty(0, dtype=np.int64),
                   poses_true=np.empty((0, 3)), poses_dr=np.empty((0, 3)), pose_offsets=zeros.copy(),
                   labels=np.asarray(labels, dtype=np.int64), split=np.asarray(split, dtype="U5"),
                   rooms=np.array(list(classes), dtype=str), images=np.asarray(images), spec_json=spec_json)
