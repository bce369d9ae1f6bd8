"""The benchmark matrix: cells (data source at a seed, method, params), their keys and seeds.

Lists in a ``[[method]]`` table's ``params`` expand by Cartesian product. A cell's key is a
hash of its canonical, order-independent description, so reordering a TOML file changes no
key and changing any value changes it; the cell's ``random_state`` derives from its key.
"""

from __future__ import annotations

import hashlib
import inspect
import itertools
import json
from dataclasses import dataclass
from typing import Any

from gslbench.datasets.errors import InputError
from gslbench.datasets.source import DataSource
from gslbench.methods.base import ImageMethod, load_method, method_parameters

from gslbench.benchmark.harness.config import BenchmarkConfig, MethodEntry


def canonical_json(value: Any) -> str:
    """Order-independent JSON text (sorted keys; tuples as lists)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def cell_key(source: DataSource, method: str, params: dict[str, Any]) -> str:
    """16 hex digits of the sha256 of the cell's canonical JSON: the source's
    :meth:`~gslbench.datasets.source.DataSource.cell_payload` (the seed is inside it) plus the
    method and its params."""
    text = canonical_json(source.cell_payload() | {"method": method, "params": params})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def derived_seed(key: str) -> int:
    """A per-cell integer seed in [0, 2**31) derived from the cell key."""
    return int(key, 16) % (2**31)


def paired_seed(source: DataSource, method: str, params: dict[str, Any], paired: tuple[str, ...] = ()) -> int:
    """A cell's ``random_state``: the derived seed of its key without the ``paired`` parameters
    (with none paired, the seed of the cell's own key)."""
    return derived_seed(cell_key(source, method, {k: v for k, v in params.items() if k not in paired}))


@dataclass(frozen=True, eq=False)
class Cell:
    """One unit of work: train one method variant on one dataset, test it on every condition.

    Attributes
    ----------
    source : DataSource
        The data at the cell's seed.
    method : str
        Registered method name.
    params : dict
        The variant's parameters as the config gives them (identify the cell).
    variant : str
        Readable label, e.g. ``"rfnn features=3"``.
    key : str
        :func:`cell_key` of (source, method, params).
    """

    source: DataSource
    method: str
    params: dict[str, Any]
    variant: str
    key: str

    @property
    def seed(self) -> int:
        """The dataset seed."""
        return self.source.seed

    def estimator_params(self, method_cls: type) -> dict[str, Any]:
        """Constructor arguments: :attr:`params`, plus ``random_state`` if the class takes one
        and the config does not set it.

        The ``random_state`` is :func:`paired_seed`: variants that differ only in the method's
        ``paired_params`` (switches such as the Kohonen's ``prune_dormant``) get the same one, so
        their difference is the switch's, not the seed's; it derives from the source's
        :meth:`~gslbench.datasets.source.DataSource.seed_source` (the tour lengths of one dataset
        share it) and from :meth:`~gslbench.methods.base.Method.seeded_as` (a wrapper gets its
        base's).
        """
        params = dict(self.params)
        if "random_state" in method_parameters(method_cls) and "random_state" not in params:
            seeded = getattr(method_cls, "seeded_as", None)
            name, own, paired = (seeded(self.method, self.params) if callable(seeded)
                                 else (self.method, self.params, tuple(getattr(method_cls, "paired_params", ()))))
            params["random_state"] = paired_seed(self.source.seed_source(), name, own, paired)
        return params


def param_grid(params: dict[str, tuple[Any, ...]]) -> list[dict[str, Any]]:
    """Cartesian product of the candidate values, keys in sorted order."""
    names = sorted(params)
    return [dict(zip(names, combo)) for combo in itertools.product(*(params[n] for n in names))]


def _format(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"))


def _plain(value: Any) -> Any:
    """``value`` with tuples as lists (TOML arrays are tuples, defaults may be either)."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value


def same_value(a: Any, b: Any) -> bool:
    """Whether a config value equals a default: numbers by value (``1 == 1.0``), a bool only
    equal to a bool, sequences element by element."""
    a, b = _plain(a), _plain(b)
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # e.g. arrays compared element-wise
        return False


def variant_label(entry: MethodEntry, params: dict[str, Any], defaults: dict[str, Any] | None = None) -> str:
    """The entry's label (or method name), then ``key=value`` for every parameter that is
    expanded (a list in the config) or differs from the method's default, in key order.

    A parameter fixed at a non-default value is shown too (``rfnn max_epochs=60``), so that no
    modified variant reads as the method's default. ``defaults``: the constructor's defaults
    (:func:`gslbench.methods.base.method_parameters`); a parameter without one is always shown.
    """
    defaults = {} if defaults is None else defaults
    empty = inspect.Parameter.empty

    def shown(key: str) -> bool:
        default = defaults.get(key, empty)
        return len(entry.params[key]) > 1 or default is empty or not same_value(params[key], default)

    return " ".join([entry.label or entry.name, *(f"{k}={_format(params[k])}" for k in sorted(entry.params) if shown(k))])


def expand(config: BenchmarkConfig) -> list[Cell]:
    """Every cell of the config, seed by seed, then in ``[[method]]`` and grid order.

    Raises
    ------
    InputError
        If two ``[[method]]`` entries produce the same cell, or two different cells the same
        variant label (give the entries distinct ``label`` values).
    """
    cells: list[Cell] = []
    seen_keys: dict[str, str] = {}
    seen_variants: dict[str, str] = {}
    for source in config.sources():
        for i, entry in enumerate(config.methods):
            where = f"{config.path}: [[method]] #{i + 1}"
            defaults = method_parameters(load_method(entry.name))
            for params in param_grid(entry.params):
                key = cell_key(source, entry.name, params)
                variant = variant_label(entry, params, defaults)
                identity = canonical_json({"method": entry.name, "params": params})
                if key in seen_keys:
                    raise InputError(f"{where}: repeats the cell {variant!r} of {seen_keys[key]}; remove one of them")
                if seen_variants.setdefault(variant, identity) != identity:
                    raise InputError(f"{where}: variant name {variant!r} is used twice; give the entries distinct labels")
                seen_keys[key] = where
                cells.append(Cell(source=source, method=entry.name, params=params, variant=variant, key=key))
    return cells


def skip_reason(cell: Cell) -> str | None:
    """The method's reason to skip the cell (``Method.invalid_reason``), or ``None``.

    On a source that gives images (:attr:`~gslbench.datasets.source.DataSource.given_images`,
    e.g. the digits) only image methods run: a method that does not take images (not an
    :class:`~gslbench.methods.base.ImageMethod`) is skipped. The built-in methods check
    ``invalid_reason`` on the paper's 29 x 29 room character, so on given images it is not
    asked; the method's own ``fit`` validates its params for the input it is given (a bad
    value fails the cell with the method's message).
    """
    cls = load_method(cell.method)
    if cell.source.given_images:
        if not issubclass(cls, ImageMethod):
            return (f'source = "{cell.source.name}" gives images: {cell.method} is not an image method (it '
                    "prepares sonar runs, not images); only image methods run on it")
        return None
    return cls.invalid_reason(dict(cell.params))
