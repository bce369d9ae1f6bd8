"""Dataset specs: everything that determines a generated dataset, validated and hashable.

A spec is built from the ``[dataset]`` table of a benchmark config (all keys optional; the
defaults are the paper's protocol) with :meth:`DatasetSpec.from_mapping`. Its :meth:`key` is a
hash of its canonical JSON, used for the on-disk cache and the harness's cell keys.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from gslbench.datasets.bounds import bounded
from gslbench.datasets.errors import InputError

#: readings of §2.2.2's rotation corruption (the kernel codes are in ``simulator.robot``)
ROTATION_ERRORS = ("accumulate", "per_leg", "per_run")
ROTATION_ERROR_DEFAULT = "accumulate"


@dataclass(frozen=True)
class Corruption:
    """Ranges of the paper's 6-sigma Gaussian corruption (§2.2.1-2.2.2).

    Attributes
    ----------
    sonar : float
        C_s in [0, 1]: R_sens = R_calc * (1 + e), e in [-C_s, C_s].
    rotation_deg : float
        C_r in [0, 180] degrees: error added to every turn, in [-C_r, C_r].
    translation : float
        C_t in [0, 1]: every translation is scaled by (1 + e), e in [-C_t, C_t].
    """

    sonar: float = 0.0
    rotation_deg: float = 0.0
    translation: float = 0.0

    def validate(self, where: str) -> "Corruption":
        """Raise :class:`InputError` naming ``where`` if a range is out of bounds; return self."""
        for name in ("sonar", "rotation_deg", "translation"):
            bounded(getattr(self, name), f"{where}.{name}", f"corruption.{name}")
        return self


#: SonarSpec fields that simulate a real ring's faults (left out of the spec's JSON when 0)
SONAR_FAULTS = ("dropout_rate", "false_echo_rate")


@dataclass(frozen=True)
class SonarSpec:
    """The sonar ring (defaults: a Polaroid 6500 ring of 24 transducers at 15 degrees).

    Attributes
    ----------
    transducers : int
        Transducers evenly spaced around the robot.
    beam_deg : float
        Full cone angle; 0 means a single ray along the axis.
    incidence_cutoff_deg : float
        Specular surfaces echo only when hit within this angle of their normal.
    min_range, max_range : float
        Polaroid 6500 limits in metres; no point is mapped when nothing echoes in range.
    sub_rays : int
        Rays sampling the cone (ignored when ``beam_deg`` is 0).
    dropout_rate : float
        Probability that a reading's echo is lost (a max-range reading: no point); 0 = the
        paper's ideal ring (:func:`gslbench.datasets.simulator.sonar.sensor_faults`).
    false_echo_rate : float
        Probability that a reading is a short false echo (crosstalk), uniform between
        ``min_range`` and the true range; 0 = none.
    """

    transducers: int = 24
    beam_deg: float = 30.0
    incidence_cutoff_deg: float = 40.0
    min_range: float = 0.15
    max_range: float = 10.7
    sub_rays: int = 7
    dropout_rate: float = 0.0
    false_echo_rate: float = 0.0


#: what the simulated robot senses with (``[dataset] sensor``); "sonar" is the paper's ring
SENSORS = ("sonar", "laser")
SENSOR_DEFAULT = "sonar"


@dataclass(frozen=True)
class LaserSpec:
    """A front laser scanner (``sensor = "laser"``; defaults: the SICK LMS of the real log
    ``freiburg-079`` thinned to 24 beams, docs/real_logs.md).

    The beams start at ``-fov_deg / 2`` (the robot's right) and step ``fov_deg / beams``
    counter-clockwise, as a CARMEN ``FLASER`` scan. Each beam is one ray from the robot's
    centre; every surface it meets returns (a laser's diffuse reflection: no incidence cut-off,
    no corner echo). A return in [``min_range``, ``max_range``] gives a point; the range gets the
    split's sonar corruption C_s (R_sens = R_calc * (1 + e), as the ring).

    Attributes
    ----------
    beams : int
    fov_deg : float
    min_range, max_range : float
    """

    beams: int = 24
    fov_deg: float = 180.0
    min_range: float = 0.0
    max_range: float = 80.99


@dataclass(frozen=True)
class ExplorationSpec:
    """How the robot explores a room; heading error accumulates per turn, so this sets difficulty.

    Attributes
    ----------
    waypoints : int
        Waypoints visited per data set after the south-west extreme (each costs one turn).
    min_leg_m : float
        Shortest straight leg between waypoints.
    fire_every_m : float
        Distance travelled between two firings of the whole ring.
    robot_radius_m : float
        Radius of the disc robot: the planner keeps its whole disc clear of walls and furniture.
    """

    waypoints: int = 8
    min_leg_m: float = 1.0
    fire_every_m: float = 0.5
    robot_radius_m: float = 0.25


@dataclass(frozen=True)
class DatasetSpec:
    """Everything that determines a generated dataset (the ``[dataset]`` table of a config).

    Attributes
    ----------
    rooms : str or tuple of str
        ``"builtin"`` or a folder of room JSON files; a tuple of these mixes room sets (the
        classes: each set's rooms in turn, in the given order).
    train_per_room, test_per_room : int
        Data sets per room; the paper's 160 / 180 over 10 rooms are 16 / 18.
    train_corruption, test_corruption : Corruption
        Corruption ranges of each split (the paper tests with larger corruption than it trains).
        With :attr:`train_corruption_mix`, ``train_corruption`` is the mix's widest ranges (each
        axis's largest), what the rows' ``train_*`` columns record.
    train_corruption_mix : tuple of Corruption
        A mixed training set (issue 26): each training run draws one of these corruptions,
        uniformly, from its own stream (:func:`gslbench.datasets.simulator.generate.run_corruption`);
        empty (the default): every training run at ``train_corruption``. Test sets never change.
    start_heading_error_deg : float
        Initial heading error of the lost robot, uniform in [-e, e] (disorientation studies).
    sonar : SonarSpec
    exploration : ExplorationSpec
    seed : int
        Seed of every random draw of the dataset.
    test_furniture_shift_m : float
        Test sets only: each obstacle is moved by a random offset of length up to this many
        metres (kept inside the walls and clear of walls and other obstacles). The training
        sets keep the room file's floor plan. 0 (the paper's static rooms, §5.3) by default.
    test_furniture_remove : float
        Test sets only: probability that each obstacle is removed. 0 by default.
    rotation_error : {"accumulate", "per_leg", "per_run"}
        The reading of §2.2.2's rotation corruption (:mod:`gslbench.datasets.simulator.robot`):
        every turn's error stays in the heading (default), a fresh error per leg, or one error
        per run.
    sensor : {"sonar", "laser"}
        The ring of :attr:`sonar` (the paper's, default) or the front laser of :attr:`laser`.
    laser : LaserSpec
        Used with ``sensor = "laser"`` only.
    """

    rooms: str | tuple[str, ...] = "builtin"
    train_per_room: int = 16
    test_per_room: int = 18
    train_corruption: Corruption = field(default_factory=lambda: Corruption(0.05, 9.0, 0.05))
    test_corruption: Corruption = field(default_factory=lambda: Corruption(0.15, 18.0, 0.10))
    start_heading_error_deg: float = 0.0
    sonar: SonarSpec = field(default_factory=SonarSpec)
    exploration: ExplorationSpec = field(default_factory=ExplorationSpec)
    seed: int = 0
    test_furniture_shift_m: float = 0.0
    test_furniture_remove: float = 0.0
    rotation_error: str = "accumulate"
    sensor: str = SENSOR_DEFAULT
    laser: LaserSpec = field(default_factory=LaserSpec)
    train_corruption_mix: tuple[Corruption, ...] = ()

    # ------------------------------------------------------------------ hashing
    def to_dict(self) -> dict[str, Any]:
        """The spec as plain JSON-able data (nested dicts).

        ``rotation_error`` at its default (``"accumulate"``), the sonar fault rates at their
        default 0, an empty ``train_corruption_mix``, and ``sensor``/``laser`` with the default sonar are left out, so that the specs,
        cache keys and cell keys of every config written before those options existed stay the same.
        """
        data = dataclasses.asdict(self)
        if data["sensor"] == SENSOR_DEFAULT:
            del data["sensor"], data["laser"]
        if data["rotation_error"] == ROTATION_ERROR_DEFAULT:
            del data["rotation_error"]
        if not data["train_corruption_mix"]:
            del data["train_corruption_mix"]
        else:
            data["train_corruption_mix"] = [dict(c) for c in data["train_corruption_mix"]]
        for name in SONAR_FAULTS:
            if data["sonar"][name] == 0:
                del data["sonar"][name]
        return data

    def canonical_json(self) -> str:
        """Order-independent JSON text of the spec."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def key(self) -> str:
        """A stable 16-hex-digit hash of the canonical spec and of the room files' contents.

        The rooms enter by content (:func:`gslbench.datasets.rooms.rooms_digest`), so editing a room
        file gives a new key: no stale cached dataset or finished cell is reused.
        """
        from gslbench.datasets.rooms import rooms_digest  # rooms imports geometry; keep spec light to import

        text = self.canonical_json() + rooms_digest(self.rooms)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def replace(self, **changes: Any) -> "DatasetSpec":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ parsing
    @classmethod
    def from_mapping(cls, table: Mapping[str, Any], where: str = "[dataset]") -> "DatasetSpec":
        """Build and validate a spec from a config's ``[dataset]`` table.

        ``seeds`` (a list, used by the harness) is accepted and ignored here; ``seed`` sets the seed.

        Every number goes through :func:`gslbench.datasets.bounds.bounded` (ranges:
        :data:`gslbench.datasets.bounds.BOUNDS`).

        Raises
        ------
        InputError
            One line naming ``where``, the key, the reason and the allowed values.
        """
        table = dict(table)
        table.pop("seeds", None)
        allowed = {f.name for f in fields(cls)}
        _reject_unknown(table, allowed, where)
        kwargs: dict[str, Any] = {}
        for name in ("train_corruption", "test_corruption"):
            if name in table:
                kwargs[name] = _sub(Corruption, table[name], f"{where}.{name}")
        if "train_corruption_mix" in table:
            kwargs.update(_mix(table, where))
        if "sonar" in table:
            kwargs["sonar"] = _validate_sonar(_sub(SonarSpec, table["sonar"], f"{where}.sonar", "sonar"), f"{where}.sonar")
        if "exploration" in table:
            kwargs["exploration"] = _sub(ExplorationSpec, table["exploration"], f"{where}.exploration", "exploration")
        if "laser" in table:
            kwargs["laser"] = _validate_laser(_sub(LaserSpec, table["laser"], f"{where}.laser", "laser"), f"{where}.laser")
        if "sensor" in table:
            if table["sensor"] not in SENSORS:
                raise InputError(f"{where}.sensor = {table['sensor']!r}: must be one of " + ", ".join(f'"{m}"' for m in SENSORS))
            kwargs["sensor"] = table["sensor"]
        for name in ("train_per_room", "test_per_room", "seed", "start_heading_error_deg",
                     "test_furniture_shift_m", "test_furniture_remove"):
            if name in table:
                kwargs[name] = bounded(table[name], f"{where}.{name}", name)
        if "rotation_error" in table:
            if table["rotation_error"] not in ROTATION_ERRORS:
                raise InputError(
                    f"{where}.rotation_error = {table['rotation_error']!r}: must be one of "
                    + ", ".join(f'"{m}"' for m in ROTATION_ERRORS)
                )
            kwargs["rotation_error"] = table["rotation_error"]
        if "rooms" in table:
            kwargs["rooms"] = _rooms(table["rooms"], f"{where}.rooms")
        return cls(**kwargs)


def _mix(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    """``train_corruption_mix`` (at least two distinct corruption tables) and the widest ranges as
    ``train_corruption``; refused beside an explicit ``train_corruption`` other than those ranges."""
    value, key = table["train_corruption_mix"], f"{where}.train_corruption_mix"
    if not isinstance(value, list) or len(value) < 2:
        raise InputError(f"{key} = {value!r}: must be a list of at least two corruption tables, e.g. "
                         "[{sonar = 0.05, rotation_deg = 9.0, translation = 0.05}, {sonar = 0.15, rotation_deg = 18.0, translation = 0.1}]")
    mix = tuple(_sub(Corruption, c, f"{key}[{i}]") for i, c in enumerate(value))
    if len(set(mix)) != len(mix):
        raise InputError(f"{key}: lists a corruption twice; list each once")
    widest = Corruption(*(max(getattr(c, f.name) for c in mix) for f in fields(Corruption)))
    # a spec's own dict (to_dict) holds both: an explicit train_corruption is accepted when it is the widest
    if "train_corruption" in table and _sub(Corruption, table["train_corruption"], f"{where}.train_corruption") != widest:
        raise InputError(f"{key}: give either train_corruption (one corruption) or train_corruption_mix (a mixed "
                         "training set), not both")
    return {"train_corruption_mix": mix, "train_corruption": widest}


def _rooms(value: Any, where: str) -> str | tuple[str, ...]:
    """``"builtin"``, a folder, or a list of these (a one-element list is its element, so that
    ``["builtin"]`` and ``"builtin"`` are the same dataset)."""
    items = value if isinstance(value, list) else [value]
    if not items or any(not isinstance(v, str) or not v for v in items):
        raise InputError(f'{where} = {value!r}: must be "builtin", a folder of room files, or a list of these')
    if len(set(items)) != len(items):
        raise InputError(f"{where} = {value!r}: names a room set twice; list each once")
    return items[0] if len(items) == 1 else tuple(items)


def _reject_unknown(table: Mapping[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r}; allowed keys: {', '.join(sorted(allowed))}")


def _sub(kind: type, value: Any, where: str, prefix: str = "corruption") -> Any:
    """A sub-table (corruption, sonar, exploration) with every value through :func:`bounded`."""
    if not isinstance(value, Mapping):
        raise InputError(f"{where} = {value!r}: must be a table of {', '.join(f.name for f in fields(kind))}")
    _reject_unknown(value, {f.name for f in fields(kind)}, where)
    return kind(**{k: bounded(v, f"{where}.{k}", f"{prefix}.{k}") for k, v in value.items()})


def _validate_laser(s: LaserSpec, where: str) -> LaserSpec:
    if not s.min_range < s.max_range:
        raise InputError(f"{where}: min_range {s.min_range} and max_range {s.max_range} must satisfy 0 <= min < max")
    return s


def _validate_sonar(s: SonarSpec, where: str) -> SonarSpec:
    if not s.min_range < s.max_range:
        raise InputError(f"{where}: min_range {s.min_range} and max_range {s.max_range} must satisfy 0 <= min < max")
    return s
