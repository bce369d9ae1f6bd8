"""``gslbench generate`` and ``gslbench show``: the dataset generator from the command line."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
from tabulate import tabulate

from gslbench.benchmark.harness.config import parse_dataset_table
from gslbench.benchmark.harness.preflight import check_datasets
from gslbench.datasets.characters import digitize, gross_shift
from gslbench.datasets.dataset import Dataset
from gslbench.datasets.errors import InputError
from gslbench.datasets.safe_io import atomic_write
from gslbench.datasets.buildings.spec import FURNITURE_KEYS, BuildingsSpec
from gslbench.datasets.simulator.source import RoomsSource
from gslbench.datasets.simulator.spec import DatasetSpec
from gslbench.datasets.source import DataSource


def read_source(config: Path | None) -> DataSource:
    """The data source of a benchmark config's ``[dataset]`` table (the paper's protocol without one).

    All keys are optional; with ``seeds = [...]`` the first seed is used.

    Raises
    ------
    InputError
        The file cannot be read or parsed, or the table is invalid.
    """
    if config is None:
        return RoomsSource()
    try:
        data = tomllib.loads(Path(config).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{config}: cannot read the config ({exc.strerror or exc}); give an existing TOML file") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{config}: not UTF-8 text (byte {exc.start}: {exc.reason}); save the config as UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{config}: not valid TOML ({exc})") from None
    source, seeds = parse_dataset_table(data.get("dataset", {}), Path(config))
    return source.with_seed(seeds[0])


def read_dataset_spec(config: Path | None) -> DatasetSpec:
    """The simulated-rooms spec of a config (``gslbench show`` draws one simulated room).

    Raises
    ------
    InputError
        As :func:`read_source`, or if the config's source is not the simulated rooms.
    """
    source = read_source(config)
    spec = getattr(source, "spec", None)  # the source's own spec: a simulated-rooms one, or another kind
    if not isinstance(spec, DatasetSpec):
        raise InputError(f'{config}: [dataset].source = "{source.name}": `gslbench show` draws a simulated room; '
                         "give a config of the rooms source (or none)")
    return spec


def misplacement(dataset: Dataset, indices: np.ndarray) -> np.ndarray:
    """Distance of every mapped point from its uncorrupted position, after gross shifting each cloud.

    Both the mapped cloud and the uncorrupted one (actual poses, true ranges) are gross
    shifted (paper §4.3) before comparing, so the figure measures what the methods see.
    """
    if dataset.points_true is None:
        raise InputError("dataset has no points_true array; regenerate it with this version of gslbench")
    out = []
    for i in indices:
        p0, p1 = dataset.offsets[i], dataset.offsets[i + 1]
        if p1 > p0:
            out.append(np.hypot(*(gross_shift(dataset.points[p0:p1]) - gross_shift(dataset.points_true[p0:p1])).T))
    return np.concatenate(out) if out else np.empty(0)


def summary_table(dataset: Dataset) -> str:
    """One-screen summary of a dataset: sets, points, pixels lit, points dropped, misplacement."""
    spec = dataset.spec_dict()
    simulation = spec.get("simulation", spec)  # the buildings source nests the simulator's keys
    rows = []
    for split in ("train", "test", "tour"):  # "tour": the earlier rooms of the test tours (issue 23)
        idx = dataset.indices(split)
        if len(idx) == 0:
            continue
        n_points = np.diff(dataset.offsets)[idx]
        lit = dataset.images[idx].reshape(len(idx), -1).sum(axis=1)
        dropped = sum(digitize(gross_shift(dataset.cloud(int(i))))[1] for i in idx)
        miss = misplacement(dataset, idx)
        c = simulation[f"{'train' if split == 'train' else 'test'}_corruption"]
        rows.append([
            split, f"{c['sonar']:g} / {c['rotation_deg']:g}° / {c['translation']:g}",
            len(idx), len(idx) // len(dataset.rooms),
            f"{n_points.mean():.0f} ({n_points.min()}–{n_points.max()})",
            f"{lit.mean():.0f} ({lit.min()}–{lit.max()})",
            f"{dropped} ({100 * dropped / max(1, n_points.sum()):.2f} %)",
            f"{np.median(miss):.3f}" if len(miss) else "-", f"{np.percentile(miss, 90):.3f}" if len(miss) else "-",
        ])
    headers = ["split", "C_s / C_r / C_t", "sets", "per room", "points/set", "pixels lit", "dropped", "miss med m", "miss p90 m"]
    return tabulate(rows, headers=headers, disable_numparse=True)


def generate_command(config: Path | None, out: Path) -> int:
    """Generate the data sets of CONFIG's ``[dataset]`` table, write the npz, print a summary."""
    source = read_source(config)
    if out.suffix != ".npz":
        raise InputError(f"--out {out}: the dataset file must end in .npz")
    if source.given_images:
        raise InputError(f'[dataset] source = "{source.name}": its data are images, not simulated sonar runs; '
                         "`gslbench generate` writes simulated data sets only")
    check_datasets([source], 1, str(config or "the paper's protocol"))  # before anything is written
    dataset = source.generate()
    atomic_write(out, dataset.save_npz)  # a link at --out is replaced, never written through
    origin = dataset.spec_dict().get("rooms", source.name)
    print(f"rooms ({len(dataset.rooms)}, from {origin!r}): {', '.join(dataset.rooms)}")
    print(summary_table(dataset))
    print("miss: distance of a mapped point from where it truly is (uncorrupted mapping), after gross shifting")
    print(f"wrote {out} ({dataset.n_sets} sets, spec key {source.data_key()})")
    return 0


def show_command(room: str, rooms: str = "builtin", config: Path | None = None, seed: int = 0, out: Path | None = None,
                 buildings: str | None = None, doors: str | None = None, furniture: str | None = None,
                 graph: bool = False) -> int:
    """Draw a room, its trajectories, mapped points and character, without and with corruption.

    ``room`` may be ``BUILDING[:ROOM]`` (:func:`gslbench.benchmark.cli.show_building.parse_target`):
    then the building with its rooms numbered, or that room's runs on the building map. ``graph``
    (a whole building only) also draws its room graph, as ``graph.png`` beside the figure.
    """
    from gslbench.benchmark.cli.show_building import parse_target, show_building_command
    from gslbench.benchmark.cli.show_figure import draw_room_figure

    if out is not None and out.suffix.lower() != ".png":
        raise InputError(f"--out {out}: the figure is a PNG image; give a file name ending in .png")
    target = parse_target(room, buildings)
    if target is not None:
        table = _buildings_table(config)
        table["seed"] = seed
        if doors is not None:
            table["doors"] = doors
        if furniture is not None:
            table["test_furniture"] = furniture
            if furniture == "none":  # nothing left to move
                for key in FURNITURE_KEYS:
                    table.pop(key, None)
        for line in show_building_command(*target, table, out, graph=graph):
            print(line)
        return 0
    if graph:
        raise InputError(f"show {room!r}: --graph draws a building's room graph; give BUILDING (a building folder, "
                         "or a folder name in --buildings)")

    spec = read_dataset_spec(config)
    path = draw_room_figure(room, rooms, spec, seed, out)
    print(f"wrote {path}")
    return 0


def _buildings_table(config: Path | None) -> dict:
    """The simulation keys of a buildings config's ``[dataset]`` (first door / furniture setting), or ``{}``."""
    if config is None:
        return {}
    source = read_source(config)
    if not isinstance(getattr(source, "spec", None), BuildingsSpec):
        raise InputError(f"{config}: [dataset] source = {source.name!r}; `gslbench show BUILDING` takes a buildings config")
    table = {k: v for k, v in source.to_dict().items() if k not in ("buildings", "select", "per_building")}
    for key in ("doors", "test_doors", "test_furniture"):
        if isinstance(table.get(key), list):
            table[key] = table[key][0]
    return table
