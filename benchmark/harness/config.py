"""Benchmark configs: a TOML file (DESIGN.md, "Benchmark config") parsed into validated dataclasses.

Every bad value raises :class:`gslbench.datasets.errors.InputError` with one line that starts with the
config file's path and names the key and the allowed values (the CLI prints it, exit status 2).
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec
from gslbench.methods.base import load_method, method_parameters

from gslbench.benchmark.harness.dataset_options import DatasetOptions, parse_options, split_dataset_table

TOP_LEVEL_KEYS = ("title", "description", "dataset", "method", "robustness", "execution")
METHOD_KEYS = ("name", "params", "label")
#: the test corruption's axes (§2.2.1-2.2.2)
CORRUPTION_AXES = ("sonar", "rotation_deg", "translation")
#: other test-time axes (the open studies of §5.3): axis -> the DatasetSpec field it sets in the
#: test sets only. start_heading_error_deg is the lost robot's initial heading error (§1: "a robot
#: can also become disoriented"); the furniture axes move or remove obstacles.
SPEC_AXES = {
    "start_heading_error_deg": "start_heading_error_deg",
    "furniture_shift_m": "test_furniture_shift_m",
    "furniture_remove": "test_furniture_remove",
}
#: the spec axes' ranges (DatasetSpec.from_mapping's: degrees, metres, probability)
SPEC_AXIS_RANGES = {"start_heading_error_deg": (0.0, 180.0), "furniture_shift_m": (0.0, 16.0),
                    "furniture_remove": (0.0, 1.0)}
ROBUSTNESS_AXES = (*CORRUPTION_AXES, *SPEC_AXES)
EXECUTION_KEYS = ("jobs", "backend", "scheduler")
BACKENDS = ("loky", "dask")


@dataclass(frozen=True)
class MethodEntry:
    """One ``[[method]]`` table.

    Attributes
    ----------
    name : str
        Registered method name (entry point in ``gslbench.methods``).
    params : dict
        Parameter name -> tuple of candidate values (a TOML list expands the matrix; a scalar
        is a one-value tuple). TOML arrays inside a value are tuples, so ``clone`` works.
    label : str or None
        Readable name of the entry's variants (default: the method name).
    """

    name: str
    params: dict[str, tuple[Any, ...]]
    label: str | None = None


@dataclass(frozen=True)
class Robustness:
    """The ``[robustness]`` table: test conditions at which trained models are re-tested.

    Each axis is varied alone from the dataset's test sets: the three corruption axes, and the
    :data:`SPEC_AXES` (initial heading error, furniture moved or removed), which change that
    field of the test sets only. The zero-corruption point is always added.
    """

    sonar: tuple[float, ...] = ()
    rotation_deg: tuple[float, ...] = ()
    translation: tuple[float, ...] = ()
    start_heading_error_deg: tuple[float, ...] = ()
    furniture_shift_m: tuple[float, ...] = ()
    furniture_remove: tuple[float, ...] = ()

    def to_dict(self) -> dict[str, list[float]]:
        """The axes as lists; a spec axis only when swept (so configs without one keep their key)."""
        return {a: list(getattr(self, a)) for a in ROBUSTNESS_AXES if a in CORRUPTION_AXES or getattr(self, a)}


@dataclass(frozen=True)
class Execution:
    """The ``[execution]`` table (command-line options override it).

    Attributes
    ----------
    jobs : int
        Local worker processes (joblib's loky backend); 1 runs the cells in this process.
    backend : {"loky", "dask"}
    scheduler : str or None
        Address of an existing Dask scheduler, e.g. ``"tcp://10.0.0.5:8786"`` (dask only).
    """

    jobs: int = 1
    backend: str = "loky"
    scheduler: str | None = None


@dataclass(frozen=True)
class BenchmarkConfig:
    """A parsed, validated benchmark config.

    Attributes
    ----------
    path : Path
        The file it was read from.
    text : str
        The file's text, as given (stored in the results' ``runs`` table).
    dataset : DatasetSpec
        The ``[dataset]`` table with ``seed`` left at its default; see :attr:`seeds`.
    options : DatasetOptions
        The ``[dataset]`` keys the harness handles (unknown rooms, the digits dataset).
    seeds : tuple of int
        One dataset (and one cell per method variant) per seed.
    methods : tuple of MethodEntry
    robustness : Robustness or None
    execution : Execution
    title, description : str
        Free text used by the report.
    """

    path: Path
    text: str
    dataset: DatasetSpec
    seeds: tuple[int, ...]
    methods: tuple[MethodEntry, ...]
    robustness: Robustness | None = None
    execution: Execution = field(default_factory=Execution)
    title: str = ""
    description: str = ""
    options: DatasetOptions = field(default_factory=DatasetOptions)

    def specs(self) -> list[DatasetSpec]:
        """The dataset spec of each seed, in seed order."""
        return [self.dataset.replace(seed=s) for s in self.seeds]

    def to_dict(self) -> dict[str, Any]:
        """The parsed config as plain JSON-able data."""
        return {
            "title": self.title,
            "description": self.description,
            "dataset": {k: v for k, v in self.dataset.to_dict().items() if k != "seed"} | {"seeds": list(self.seeds)}
            | self.options.to_dict(),
            "method": [
                {"name": m.name, "params": {k: list(v) for k, v in m.params.items()}, "label": m.label}
                for m in self.methods
            ],
            "robustness": None if self.robustness is None else self.robustness.to_dict(),
            "execution": {"jobs": self.execution.jobs, "backend": self.execution.backend, "scheduler": self.execution.scheduler},
        }

    def canonical_json(self) -> str:
        """Order-independent JSON text of :meth:`to_dict`."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def key(self) -> str:
        """Hash of what determines the results: dataset, seeds, methods and robustness.

        Title, description and ``[execution]`` are left out: they change no result, so editing
        them (or running with another ``--jobs``) is not a changed config.
        """
        d = self.to_dict()
        payload = {k: d[k] for k in ("dataset", "method", "robustness")}
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------- parsing
def load_config(path: str | Path) -> BenchmarkConfig:
    """Read and validate a benchmark config file.

    Parameters
    ----------
    path : str or Path
        A TOML file in the schema of DESIGN.md.

    Raises
    ------
    InputError
        One line starting with ``path``: a missing or unreadable file, bad TOML, an unknown
        key, method or parameter, an out-of-range corruption, an empty matrix, a missing
        rooms folder, or a bad ``[execution]`` value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the config ({exc.strerror or exc}); give an existing TOML file") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    return parse_config(table, path=path, text=text)


def parse_dataset_table(dataset_table: Any, path: Path) -> tuple[DatasetSpec, tuple[int, ...], DatasetOptions]:
    """Validate a config's ``[dataset]`` table: the spec (rooms folder resolved), seeds, options.

    Shared by ``gslbench run`` and ``gslbench generate``.

    Raises
    ------
    InputError
        One line naming ``path``, the key, the reason and the fix.
    """
    where = str(path)
    if not isinstance(dataset_table, Mapping):
        raise InputError(f"{where}: [dataset] must be a table")
    spec_table, _ = split_dataset_table(dataset_table)
    spec = DatasetSpec.from_mapping(spec_table, where=f"{where}: [dataset]")
    spec = resolve_rooms(spec, path, where)
    options = parse_options(dataset_table, spec, f"{where}: [dataset]")
    seeds = _seeds(dataset_table, spec.seed, where)
    return spec, seeds, options


def parse_config(table: Mapping[str, Any], path: Path, text: str = "") -> BenchmarkConfig:
    """Validate an already-parsed TOML table (see :func:`load_config`)."""
    where = str(path)
    _reject_unknown(table, TOP_LEVEL_KEYS, where, "top-level")
    title = _string(table.get("title", ""), f"{where}: title")
    description = _string(table.get("description", ""), f"{where}: description")

    spec, seeds, options = parse_dataset_table(table.get("dataset", {}), path)

    raw_methods = table.get("method")
    if raw_methods is None:
        raise InputError(f"{where}: empty matrix: no [[method]] table; add at least one, e.g. [[method]] name = \"rfnn\"")
    if not isinstance(raw_methods, list) or not all(isinstance(m, Mapping) for m in raw_methods):
        raise InputError(f"{where}: method must be an array of tables, written [[method]]")
    methods = tuple(_method(m, f"{where}: [[method]] #{i + 1}") for i, m in enumerate(raw_methods))

    robustness = None
    if "robustness" in table:
        robustness = _robustness(table["robustness"], f"{where}: [robustness]")
        if options.kind == "digits":
            raise InputError(f'{where}: [robustness] re-tests rooms at other test conditions; it does not apply to '
                             'kind = "digits": remove it')
    execution = _execution(table.get("execution", {}), f"{where}: [execution]")
    return BenchmarkConfig(
        path=path, text=text, dataset=spec.replace(seed=0), seeds=seeds, methods=methods,
        robustness=robustness, execution=execution, title=title, description=description, options=options,
    )


def _reject_unknown(table: Mapping[str, Any], allowed: tuple[str, ...], where: str, what: str) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise InputError(f"{where}: unknown {what} key {unknown[0]!r}; allowed keys: {', '.join(allowed)}")


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise InputError(f"{where} = {value!r}: must be a string")
    return value


def resolve_rooms(spec: DatasetSpec, path: Path, where: str) -> DatasetSpec:
    """A rooms folder is relative to the config file; it must exist (each one of a list too)."""
    sources = spec.rooms if isinstance(spec.rooms, tuple) else (spec.rooms,)
    resolved = []
    for source in sources:
        if source == "builtin":
            resolved.append(source)
            continue
        folder = Path(source).expanduser()
        if not folder.is_absolute():
            folder = (path.parent / folder).resolve()
        if not folder.is_dir():
            raise InputError(
                f"{where}: [dataset].rooms = {source!r}: no such folder ({folder}); "
                'give "builtin" or a folder of room JSON files (relative to the config file)'
            )
        resolved.append(str(folder))
    return spec.replace(rooms=tuple(resolved) if isinstance(spec.rooms, tuple) else resolved[0])


def _seeds(table: Mapping[str, Any], seed: int, where: str) -> tuple[int, ...]:
    if "seeds" not in table:
        return (seed,)
    if "seed" in table:
        raise InputError(f"{where}: [dataset] has both seed and seeds; keep one (seeds = [0, 1, ...] runs each)")
    seeds = table["seeds"]
    if not isinstance(seeds, list) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
        raise InputError(f"{where}: [dataset].seeds = {seeds!r}: must be a list of integers >= 0")
    if not seeds:
        raise InputError(f"{where}: empty matrix: [dataset].seeds is empty; give at least one seed")
    if len(set(seeds)) != len(seeds):
        raise InputError(f"{where}: [dataset].seeds = {seeds!r}: repeats a seed; list each seed once")
    return tuple(seeds)


def _as_value(value: Any) -> Any:
    """TOML arrays -> tuples (recursively), so parameter values are hashable and clone-safe."""
    if isinstance(value, list):
        return tuple(_as_value(v) for v in value)
    if isinstance(value, Mapping):
        return {k: _as_value(v) for k, v in value.items()}
    return value


def _method(table: Mapping[str, Any], where: str) -> MethodEntry:
    _reject_unknown(table, METHOD_KEYS, where, "[[method]]")
    if "name" not in table:
        raise InputError(f"{where}: missing key 'name'; give a registered method (see `gslbench methods`)")
    name = table["name"]
    if not isinstance(name, str):
        raise InputError(f"{where}: name = {name!r}: must be a string (see `gslbench methods`)")
    try:
        cls = load_method(name)
    except KeyError as exc:
        raise InputError(f"{where}: {exc.args[0]}") from None
    except Exception as exc:  # noqa: BLE001 -- a broken plugin is reported as bad input, one line
        raise InputError(f"{where}: method {name!r} failed to load ({type(exc).__name__}: {exc})") from None
    label = table.get("label")
    if label is not None:
        label = _string(label, f"{where}: label")
    raw = table.get("params", {})
    if not isinstance(raw, Mapping):
        raise InputError(f"{where}: params must be a table, e.g. params = {{features = [1, 2]}}")
    allowed = method_parameters(cls)
    params: dict[str, tuple[Any, ...]] = {}
    for key in sorted(raw):
        if key not in allowed:
            raise InputError(
                f"{where}: unknown parameter {key!r} of method {name!r}; allowed: {', '.join(allowed) or 'none'}"
            )
        value = raw[key]
        values = tuple(_as_value(v) for v in value) if isinstance(value, list) else (_as_value(value),)
        if not values:
            raise InputError(f"{where}: empty matrix: params.{key} = []; give at least one value")
        params[key] = values
    return MethodEntry(name=name, params=params, label=label)


def _robustness(table: Any, where: str) -> Robustness:
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table of {', '.join(ROBUSTNESS_AXES)}")
    _reject_unknown(table, ROBUSTNESS_AXES, where, "[robustness]")
    axes: dict[str, tuple[float, ...]] = {}
    for axis in ROBUSTNESS_AXES:
        values = table.get(axis, [])
        values = values if isinstance(values, list) else [values]
        for v in values:
            if axis in SPEC_AXES:
                lo, hi = SPEC_AXIS_RANGES[axis]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
                    raise InputError(f"{where}.{axis} = {v!r}: must be a number in [{lo:g}, {hi:g}]")
            else:  # the same ranges as the dataset's corruption (§2.2.1-2.2.2)
                Corruption(**{axis: v}).validate(where)
        labels = [f"{float(v):g}" for v in values]  # the condition names (runner.conditions)
        if len(set(labels)) != len(labels):
            raise InputError(f"{where}.{axis} = {values!r}: repeats a value (conditions are named "
                             f"by {', '.join(labels)}); list each value once")
        axes[axis] = tuple(float(v) for v in values)
    return Robustness(**axes)


def _execution(table: Any, where: str) -> Execution:
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table of {', '.join(EXECUTION_KEYS)}")
    _reject_unknown(table, EXECUTION_KEYS, where, "[execution]")
    jobs = table.get("jobs", 1)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"{where}.jobs = {jobs!r}: must be an integer >= 1")
    backend = table.get("backend", "loky")
    if backend not in BACKENDS:
        raise InputError(f"{where}.backend = {backend!r}: must be one of {', '.join(BACKENDS)}")
    scheduler = table.get("scheduler")
    if scheduler is not None:
        scheduler = _string(scheduler, f"{where}.scheduler")
    if backend == "dask" and not scheduler:
        raise InputError(f'{where}: backend = "dask" needs scheduler = "tcp://host:port" (or --scheduler ADDR)')
    if backend == "loky" and scheduler:
        raise InputError(f'{where}: scheduler is only used with backend = "dask"; add it or remove scheduler')
    return Execution(jobs=jobs, backend=backend, scheduler=scheduler)
