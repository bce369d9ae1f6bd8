"""``[dataset]`` keys the harness handles itself, beside the generator's :class:`~gslbench.datasets.simulator.spec.DatasetSpec`.

Two open studies of the paper need data the generator's spec does not describe:

- ``unknown_rooms = ["storage"]`` (§5.3, "the effects of other unknown objects ... have not yet
  been tested"): those rooms' training sets are withheld, their test sets stay, labelled -1
  (unknown); the trained model knows the other rooms only;
- ``kind = "digits"`` (§5.2, "can the RFNN perform as well as the OCR network on the same
  handwritten data?"): scikit-learn's bundled 8 x 8 handwritten digits instead of rooms
  (:mod:`gslbench.datasets.digits.images`), with ``digits_binary`` and ``digits_test_fraction``.

Defaults leave a config's cells, keys and rows exactly as without these keys.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from typing import Any, Mapping

from gslbench.datasets.errors import InputError
from gslbench.datasets.rooms import load_rooms
from gslbench.datasets.simulator.spec import DatasetSpec

KINDS = ("rooms", "digits")
#: the keys of this module (the rest of ``[dataset]`` goes to DatasetSpec.from_mapping)
OPTION_KEYS = ("kind", "unknown_rooms", "digits_binary", "digits_test_fraction", "validation")
DIGITS_KEYS = ("digits_binary", "digits_test_fraction")
#: ``[dataset]`` keys that still mean something with kind = "digits"
DIGITS_ALLOWED = ("kind", "seed", "seeds", *DIGITS_KEYS)


@dataclass(frozen=True)
class DatasetOptions:
    """The harness-level ``[dataset]`` options (module docstring).

    Attributes
    ----------
    kind : {"rooms", "digits"}
        Simulated rooms (the paper's data) or scikit-learn's handwritten digits.
    unknown_rooms : tuple of str
        Rooms whose training sets are withheld; their test sets must come out as unknown.
    digits_binary : bool
        Digits only: binarize the 0-16 pixel counts at >= 8 (the paper's OCR comparison uses
        binary input, §5.2), else scale them to [0, 1].
    digits_test_fraction : float
        Digits only: fraction of the 1797 images in the test split (stratified by digit, the
        split seeded by the dataset seed).
    validation : int
        Rooms only, for tuning studies: hold out the last ``validation`` training runs of every
        room as the test split (a validation split; the dataset's test sets are not generated,
        ``test_per_room`` must be 0). 0 (off) by default.
    """

    kind: str = "rooms"
    unknown_rooms: tuple[str, ...] = ()
    digits_binary: bool = True
    digits_test_fraction: float = 0.5
    validation: int = 0

    @property
    def is_default(self) -> bool:
        """Whether these are the plain rooms protocol's options (no study option set)."""
        return self == DatasetOptions()

    def to_dict(self) -> dict[str, Any]:
        """The options that differ from the defaults (the defaults add nothing to keys)."""
        default = DatasetOptions()
        return {f.name: (list(v) if isinstance(v, tuple) else v) for f in dataclasses.fields(self)
                if (v := getattr(self, f.name)) != getattr(default, f.name)}

    def describe(self, spec: DatasetSpec) -> dict[str, Any]:
        """What determines a cell's data: the spec (rooms) or the digits split, plus the options."""
        if self.kind == "digits":
            return {"kind": "digits", "seed": spec.seed, "digits_binary": self.digits_binary,
                    "digits_test_fraction": self.digits_test_fraction}
        return spec.to_dict() | self.to_dict()

    def dataset_key(self, spec: DatasetSpec) -> str:
        """The ``dataset_key`` of a row: the spec's key (rooms), or a hash of the digits split."""
        if self.kind != "digits":
            return spec.key()
        text = json.dumps(self.describe(spec), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def split_dataset_table(table: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split a ``[dataset]`` table into (DatasetSpec keys, option keys of this module)."""
    spec_keys = {k: v for k, v in table.items() if k not in OPTION_KEYS}
    option_keys = {k: v for k, v in table.items() if k in OPTION_KEYS}
    return spec_keys, option_keys


def parse_options(table: Mapping[str, Any], spec: DatasetSpec, where: str) -> DatasetOptions:
    """Validate the option keys of a whole ``[dataset]`` table against its (rooms-resolved) spec.

    Parameters
    ----------
    table : mapping
        The whole ``[dataset]`` table (spec keys included: kind = "digits" refuses room keys).
    spec : DatasetSpec
        The parsed spec, rooms folder resolved (``unknown_rooms`` must name its rooms).
    where : str
        Prefix of error messages, e.g. ``"paper.toml: [dataset]"``.

    Raises
    ------
    InputError
        One line naming the key, the reason and the fix.
    """
    kind = table.get("kind", "rooms")
    if kind not in KINDS:
        raise InputError(f"{where}.kind = {kind!r}: must be one of {', '.join(KINDS)}")
    if kind == "digits":
        extra = sorted(set(table) - set(DIGITS_ALLOWED))
        if extra:
            raise InputError(
                f'{where}.{extra[0]}: does not apply to kind = "digits" (scikit-learn\'s 8 x 8 handwritten '
                f"digits, no rooms); remove it, or use only {', '.join(DIGITS_ALLOWED)}"
            )
        return DatasetOptions(kind="digits", digits_binary=_binary(table, where),
                              digits_test_fraction=_fraction(table, where))
    for key in DIGITS_KEYS:
        if key in table:
            raise InputError(f'{where}.{key}: applies only to kind = "digits"; remove it or set kind = "digits"')
    return DatasetOptions(unknown_rooms=_unknown_rooms(table.get("unknown_rooms", []), spec, where),
                          validation=_validation(table.get("validation", 0), spec, where))


def _validation(value: Any, spec: DatasetSpec, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(f"{where}.validation = {value!r}: must be an integer >= 0 (training runs per room held out)")
    if value and not value < spec.train_per_room:
        raise InputError(f"{where}.validation = {value}: must be below train_per_room ({spec.train_per_room}), "
                         "so that every room keeps training runs")
    if value and spec.test_per_room:
        raise InputError(f"{where}.validation = {value}: the test split is the held-out training runs; "
                         "set test_per_room = 0 (no test set is generated)")
    return value


def _binary(table: Mapping[str, Any], where: str) -> bool:
    value = table.get("digits_binary", True)
    if not isinstance(value, bool):
        raise InputError(f"{where}.digits_binary = {value!r}: must be true (binarize at >= 8) or false (scale to [0, 1])")
    return value


def _fraction(table: Mapping[str, Any], where: str) -> float:
    value = table.get("digits_test_fraction", 0.5)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.1 <= value <= 0.9:
        raise InputError(f"{where}.digits_test_fraction = {value!r}: must be a number in [0.1, 0.9], e.g. 0.5")
    return float(value)


def _unknown_rooms(value: Any, spec: DatasetSpec, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(f'{where}.unknown_rooms = {value!r}: must be a list of room names, e.g. ["storage"]')
    if not value:
        return ()
    if len(set(value)) != len(value):
        raise InputError(f"{where}.unknown_rooms = {value!r}: repeats a room; list each room once")
    names = [room.name for room in load_rooms(spec.rooms)]
    for name in value:
        if name not in names:
            raise InputError(f"{where}.unknown_rooms: {name!r} is not a room of the set; choose from {', '.join(names)}")
    if len(names) - len(value) < 2:
        raise InputError(f"{where}.unknown_rooms = {value!r}: leaves {len(names) - len(value)} known room(s); "
                         "a classifier needs at least 2, so withhold fewer rooms")
    return tuple(value)
