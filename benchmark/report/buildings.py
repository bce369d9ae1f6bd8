"""The report's buildings section: results per real building (issue 13).

Shown when the results have a ``building`` column with values (the buildings data source):
per building its rooms, the rooms left out (larger than the problem space) and its lookalike
rooms; accuracy per method, door setting and test furniture with 95 % confidence intervals;
the confusion matrix of the hardest building; a map of that building with its rooms numbered
and the characters of its lookalike rooms; the source of the maps.

The furnished columns are either datasets of their own (``test_furniture = "drawn"``) or the
same trained models re-tested on furnished test sets (``[robustness] furniture_drawn = [1]``);
likewise the unfurnished columns of furnished datasets re-tested without furniture
(``furniture_drawn = [0]``).

Confidence intervals: over seeds (Student-t) when a condition has several seeds; with one seed,
the Wilson score interval of the accuracy over that building's test sets (a binomial interval:
it covers the sampling of test sets, not of training sets).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from gslbench.benchmark.report import data as rd
from gslbench.benchmark.report.context import ReportContext
from gslbench.benchmark.report.regimes import with_floor_plan
from gslbench.benchmark.report.tables import md_text
from gslbench.datasets.errors import InputError
from gslbench.datasets.safe_io import atomic_write, safe_file_name

MAPS_SOURCE = (
    "The floor maps are the test maps of Bormann, Jordan, Li, Hampp and Hägele, \"Room Segmentation: Survey, "
    "Implementation, and Analysis\", ICRA 2016 (repository ipa320/ipa_coverage_planning, folder "
    "`ipa_room_segmentation/common/files/test_maps`; many of its maps come from the Radish robotics data set "
    "repository), with their hand-labelled room segmentations and furnished variants. Licence of that package: "
    "LGPL for academic and non-commercial use; for commercial use, contact Fraunhofer IPA. The maps are read from "
    "`../shared/buildings` and are not part of this repository."
)


#: the conditions of the robustness axis furniture_drawn = 1 and 0
FURNISHED = "robustness:furniture_drawn=1"
UNFURNISHED = "robustness:furniture_drawn=0"


def interval_text(t: pd.DataFrame) -> str:
    """What :func:`accuracy_cell`'s intervals are over, and the seeds of ``t``."""
    seeds = sorted(set(t["seed"]))
    ci = ("mean ± 95 % Student-t half-width over seeds" if len(seeds) > 1
          else "accuracy [95 % Wilson interval over the building's test sets], one seed")
    return f"{ci}; seeds {', '.join(map(str, seeds))}"


def accuracy_cell(g: pd.DataFrame) -> str:
    """``mean ± CI`` in percent over seeds, or ``acc [low, high]`` (Wilson) for one seed."""
    if g.empty:
        return "–"
    if g["seed"].nunique() > 1:
        m, h = rd.mean_ci(g["accuracy"] * 100)
        return f"{m:.1f} ± {h:.1f}"
    row = g.iloc[0]
    n = int(row["n_test"])
    lo, hi = rd.wilson(float(row["accuracy"]) * n, n)
    return f"{row['accuracy'] * 100:.1f} [{lo * 100:.0f}–{hi * 100:.0f}]"


def _conditions(t: pd.DataFrame) -> list[tuple[str, str]]:
    # by training doors (closed first), then the same doors in the test sets first, then no furniture first
    return sorted({(d, f) for d, f in zip(t["doors"], t["test_furniture"])},
                  key=lambda c: (not c[0].startswith("closed"), "→" in c[0], c[1] != "none", c))


def _doors_label(t: pd.DataFrame) -> pd.DataFrame:
    """``doors`` as the training setting, and ``training→test`` where the test sets had the other (``test_doors``)."""
    if "test_doors" not in t.columns:
        return t
    other = t["test_doors"].notna() & (t["test_doors"] != t["doors"])
    return t.assign(doors=t["doors"].where(~other, t["doors"] + "→" + t["test_doors"].fillna("")))


def _building_facts(ctx: ReportContext, names: list[str]) -> tuple[str, dict, object]:
    """The facts table; also the loaded buildings by name and the source (or an explanation)."""
    from gslbench.datasets.buildings.lookalikes import lookalike_groups, lookalike_pairs

    try:
        source = ctx.data.source_at_first_seed()
        buildings = {b.name: b for b in source.spec.replace(select=tuple(names)).load()}
    except (InputError, OSError) as exc:
        return f"(the building maps could not be read to list their rooms: {exc})", {}, None
    rows, groups = [], {}
    for name in names:
        b = buildings[name]
        pairs = lookalike_pairs(b)
        groups[name] = lookalike_groups(pairs)
        left = ", ".join(f"{r.number} ({r.size_m[0]:.1f} m × {r.size_m[1]:.1f} m)" if r.reason.startswith("too large")
                         else f"{r.number} ({r.reason})" for r in b.left_out) or "none"
        looks = "; ".join("{" + ", ".join(str(r.number) for r in g) + "}" for g in groups[name]) or "none"
        rows.append(f"| {md_text(name)} | {b.map.shape[1]} × {b.map.shape[0]} | {len(b.rooms)} | {left} | {len(pairs)} | "
                    f"{sum(len(g) for g in groups[name])} | {looks} |")
    head = ("| building | map (px) | rooms (classes) | rooms left out (too large: its size; else the reason) | lookalike pairs | rooms in lookalike groups | lookalike groups (room numbers) |\n"
            "|---|---|---|---|---|---|---|")
    return head + "\n" + "\n".join(rows), {"buildings": buildings, "groups": groups}, source


def buildings(ctx: ReportContext) -> str | None:
    """The buildings section (module docstring), or ``None`` without building results."""
    r = ctx.data.results
    if "building" not in r.columns or r["building"].isna().all():
        return None
    # the main rows, and the same models re-tested with the other test furniture (not when it is their own)
    own = r[r["condition"] == "test"].drop_duplicates("cell_key").set_index("cell_key")["test_furniture"]
    other = r["condition"].isin([FURNISHED, UNFURNISHED]) & (r["test_furniture"] != r["cell_key"].map(own))
    t = _doors_label(r[((r["condition"] == "test") | other) & (r["status"] == "ok") & r["building"].notna()])
    if "tour_rooms" in t.columns:  # single rooms here (older rows: NULL); the tours have their section
        t = t[t["tour_rooms"].fillna(1) == 1]
    names = sorted(set(t["building"]))
    conditions = _conditions(t)
    facts, loaded, source = _building_facts(ctx, [n for n in names if "+" not in n])
    parts = ["## Buildings", "Rooms of real floor maps, one classification per building (its rooms are the classes). "
             "Lookalike rooms: floor outlines within 0.10 m after a rigid motion (their walls alone cannot tell them apart).",
             facts]
    variants = ctx.best if not ctx.best.empty else None
    order = list(variants["variant"]) if variants is not None else sorted(set(t["variant"]))
    plan = set(t.loc[with_floor_plan(t), "variant"]) if len(t) else set()
    without = [v for v in order if v not in plan]
    parts += [f"Accuracy (%) per building, method and condition ({interval_text(t)}):",
              _accuracy_table(t, names, without or order, conditions)]
    if plan and without:  # issue 16: another information regime, a table of its own
        parts += ["**With the floor plan** (given the building's occupancy map, which the methods above never see: "
                  "an upper reference, not a competitor):",
                  _accuracy_table(t, names, [v for v in order if v in plan], conditions)]
    hardest = _hardest(t[~t["variant"].isin(plan)] if without else t, without or order, conditions[0] if conditions else None)
    if hardest is not None:
        parts.append(_confusion(ctx, t, *hardest))
        if loaded:
            parts.append(_gallery(ctx, loaded, source, hardest[0]))
    parts += ["**Source of the maps.** " + MAPS_SOURCE]
    return "\n\n".join(p for p in parts if p)


def _accuracy_table(t: pd.DataFrame, names: list[str], variants: list[str], conditions: list[tuple[str, str]]) -> str:
    """Accuracy per building (rows) and condition (columns) of the given variants."""
    header = "| building | method | " + " | ".join(f"doors {d}, furniture {f}" for d, f in conditions) + " |"
    lines = [header, "|---|---|" + "---|" * len(conditions)]
    for name in names:
        for variant in variants:
            g = t[(t["building"] == name) & (t["variant"] == variant)]
            if g.empty:
                continue
            cells = [accuracy_cell(g[(g["doors"] == d) & (g["test_furniture"] == f)]) for d, f in conditions]
            lines.append(f"| {md_text(name)} | {md_text(variant)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _hardest(t: pd.DataFrame, order: list[str], condition) -> tuple[str, str, str] | None:
    """(building, variant, condition label) where the best method of the first condition is least accurate."""
    if condition is None:
        return None
    d, f = condition
    c = t[(t["doors"] == d) & (t["test_furniture"] == f) & ~t["building"].str.contains("+", regex=False)]
    if c.empty:
        return None
    best = c.groupby(["building", "variant"])["accuracy"].mean().groupby("building").max()
    building = str(best.idxmin())
    variant = str(c[c["building"] == building].groupby("variant")["accuracy"].mean().idxmax())
    return building, variant, f"doors {d}, furniture {f}"


def _confusion(ctx: ReportContext, t: pd.DataFrame, building: str, variant: str, label: str) -> str:
    d, f = (label.split(", ")[0].removeprefix("doors "), label.split(", ")[1].removeprefix("furniture "))
    g = t[(t["building"] == building) & (t["variant"] == variant) & (t["doors"] == d) & (t["test_furniture"] == f)]
    g = g[g["y_true"].notna() & g["y_pred"].notna()]
    if g.empty:
        return ""
    rooms, counts = room_confusion(g)

    def draw(path: Path) -> None:
        draw_confusion(path, counts, rooms, f"{building}: {variant} ({label})")

    caption = (f"Hardest building: {md_text(building)} (the lowest best-method accuracy at {label}); confusion matrix of its best "
               f"method {md_text(variant)}, test sets summed over seeds; rows true room, columns predicted room (room numbers).")
    return "### Hardest building\n\n" + ctx.figure(safe_file_name(f"buildings_confusion_{building}", ".png"), caption, draw)


def room_confusion(g: pd.DataFrame) -> tuple[list[str], np.ndarray]:
    """The room numbers and the confusion counts (rows true, columns predicted) of result rows of one classification."""
    rooms = [r.split("/")[-1].removeprefix("room-") for r in json.loads(g["rooms"].iloc[0])]
    counts = np.zeros((len(rooms), len(rooms)), dtype=np.int64)
    for yt, yp in zip(g["y_true"], g["y_pred"]):
        np.add.at(counts, (np.asarray(json.loads(yt), int), np.asarray(json.loads(yp), int)), 1)
    return rooms, counts


def draw_confusion(path: Path, counts: np.ndarray, rooms: list[str], title: str) -> None:
    """Draw a confusion matrix of rooms into ``path`` (png, through the safe write layer)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    size = max(5.0, 0.16 * len(rooms) + 2)
    fig, ax = plt.subplots(figsize=(size, size))
    ax.imshow(counts, cmap="Blues")
    ax.set_xticks(range(len(rooms)), rooms, fontsize=6, rotation=90)
    ax.set_yticks(range(len(rooms)), rooms, fontsize=6)
    ax.set_xlabel("predicted room")
    ax.set_ylabel("true room")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, dpi=100, format="png", metadata={"Software": None}), path.parent)
    plt.close(fig)


def _gallery(ctx: ReportContext, loaded: dict, source, building: str) -> str:
    """The hardest building's map with its rooms numbered, and characters of its lookalike rooms."""
    from gslbench.benchmark.report.building_map import draw_building_map
    from gslbench.datasets.buildings.generate import generate_buildings

    b = loaded["buildings"][building]
    groups = loaded["groups"][building]
    out = ["### Gallery"]

    def draw_map(path: Path) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        h, w = b.map.shape
        fig, ax = plt.subplots(figsize=(min(14, 3 + w / 100), min(12, 2 + h / 100)))
        draw_building_map(ax, b)
        ax.set_title(f"{building}: {len(b.rooms)} rooms numbered; left out (too large) in red")
        fig.tight_layout()
        atomic_write(path, lambda f: fig.savefig(f, dpi=90, format="png", metadata={"Software": None}), path.parent)
        plt.close(fig)

    out.append(ctx.figure(safe_file_name(f"buildings_map_{building}", ".png"), f"{md_text(building)} with its rooms numbered (map.png in grey).", draw_map))
    if groups:
        group = max(groups, key=len)[:8]
        spec = source.spec.replace(select=(building,), simulation=source.spec.simulation.replace(train_per_room=0, test_per_room=1))
        data = generate_buildings(spec, splits=("test",))
        index = {name: k for k, name in enumerate(data.rooms)}
        images = [data.images[np.flatnonzero(data.labels == index[r.name])[0]] for r in group]

        def draw_chars(path: Path) -> None:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            fig, axes = plt.subplots(1, len(images), figsize=(1.8 * len(images), 2.2))
            for ax, image, room in zip(np.atleast_1d(axes), images, group):
                ax.imshow(image, origin="lower", cmap="Greys", interpolation="nearest")
                ax.set_title(f"room {room.number}", fontsize=8)
                ax.set_xticks([])
                ax.set_yticks([])
            fig.tight_layout()
            atomic_write(path, lambda f: fig.savefig(f, dpi=90, format="png", metadata={"Software": None}), path.parent)
            plt.close(fig)

        caption = (f"Characters of lookalike rooms of {md_text(building)} (rooms {', '.join(str(r.number) for r in group)}): one test "
                   f"set each at the test corruption, doors {spec.doors}, test furniture {spec.test_furniture}, seed {spec.simulation.seed}.")
        out.append(ctx.figure(safe_file_name(f"buildings_lookalikes_{building}", ".png"), caption, draw_chars))
    return "\n\n".join(out)
