"""The report's room-character gallery (paper figures 1 and 4): each room's 29 x 29 character.

The characters are regenerated from the run's ``[dataset]`` table (one set per room and split),
so the section needs the dataset generator; without it, or without the rooms folder, the section
is a one-line note.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from gslbench.benchmark.report import figures as figs
from gslbench.benchmark.harness.dataset_options import split_dataset_table
from gslbench.benchmark.report.context import ReportContext
from gslbench.datasets.errors import InputError
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec

TITLE = "## Room characters"


def _corruption_label(c: Corruption) -> str:
    return f"C_s = {c.sonar:g}\nC_r = {c.rotation_deg:g}°\nC_t = {c.translation:g}"


def characters(table: Mapping[str, Any]) -> tuple[list[str], list[tuple[str, np.ndarray]], int]:
    """One character per room without corruption, at the training and at the test corruption.

    Parameters
    ----------
    table : mapping
        The config's ``[dataset]`` table; its first seed (if any) seeds the generation.

    Returns
    -------
    rooms : list of str
    rows : list of (label, images of shape (n_rooms, 29, 29))
    seed : int
        The dataset seed used.

    Raises
    ------
    ImportError
        If the dataset generator is not installed.
    InputError
        If the table is invalid or its rooms cannot be read.
    """
    from gslbench.datasets.simulator.generate import generate

    spec = DatasetSpec.from_mapping(split_dataset_table(table)[0])  # the harness's own keys are not the spec's
    seeds = table.get("seeds")
    if seeds:
        spec = spec.replace(seed=int(seeds[0]))
    spec = spec.replace(train_per_room=1, test_per_room=1)
    clean = generate(spec.replace(train_corruption=Corruption(), test_corruption=Corruption()))
    noisy = generate(spec)
    rooms = [str(r) for r in noisy.rooms]
    rows = [("no corruption\n" + _corruption_label(Corruption()), _per_room(clean, "train", len(rooms))),
            ("train\n" + _corruption_label(spec.train_corruption), _per_room(noisy, "train", len(rooms))),
            ("test\n" + _corruption_label(spec.test_corruption), _per_room(noisy, "test", len(rooms)))]
    return rooms, rows, spec.seed


def _per_room(dataset: Any, split: str, n_rooms: int) -> np.ndarray:
    """The first image of each room in ``split``, shape (n_rooms, 29, 29)."""
    pick = [np.flatnonzero((dataset.labels == k) & (dataset.split == split))[0] for k in range(n_rooms)]
    return dataset.images[pick]


def room_characters(ctx: ReportContext) -> str | None:
    """Section 7: a gallery of each room's character, or a one-line note when it cannot be generated
    (``None`` for the digits: no rooms)."""
    if ctx.data.kind == "digits":
        return None
    table = ctx.data.config.get("dataset")
    if not isinstance(table, dict):
        return f"{TITLE}\n\nNot drawn: the database records no run config with a `[dataset]` table."
    try:
        rooms, rows, seed = characters(table)
    except ImportError as exc:
        return f"{TITLE}\n\nNot drawn: the dataset generator is not available ({exc})."
    except InputError as exc:
        return f"{TITLE}\n\nNot drawn: the run's data sets cannot be regenerated ({exc})."
    caption = (f"Each room's 29 x 29 room character (16 m x 12.7 m, south at the bottom; paper figures 1 and 4): "
               f"one data set per room generated from the run's [dataset] table with seed {seed}, without "
               "corruption, at the training corruption and at the test corruption.")
    return f"{TITLE}\n\n" + ctx.figure("room_characters.png", caption, lambda p: figs.gallery_figure(p, rooms, rows))
