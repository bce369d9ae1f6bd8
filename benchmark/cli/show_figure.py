"""The figure of ``gslbench show``: like the paper's figures 1-4, one room without and with corruption."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gslbench.datasets.characters import IMAGE_SHAPE, SPACE_HEIGHT_M, SPACE_WIDTH_M, room_character
from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.generate import SPLIT_IDS, RoomModel, SimulatedRun, simulate_run
from gslbench.datasets.rooms import find_room
from gslbench.datasets.safe_io import atomic_write, safe_file_name
from gslbench.datasets.simulator.spec import Corruption, DatasetSpec


def to_true_frame(run: SimulatedRun, xy: np.ndarray) -> np.ndarray:
    """Dead-reckoned coordinates drawn in the room's frame, anchored at the true start pose.

    The lost robot's frame starts at (0, 0) with its believed heading; rotating and shifting
    it onto the actual start pose overlays what it believes on where it really was.
    """
    x0, y0, th0 = run.poses_true[0]
    d = th0 - run.poses_dr[0, 2]
    rot = np.array([[np.cos(d), -np.sin(d)], [np.sin(d), np.cos(d)]])
    return (xy - run.poses_dr[0, :2]) @ rot.T + np.array([x0, y0])


def _draw_room(ax, room) -> None:
    for k, poly in enumerate(room.polygons()):
        closed = np.vstack([poly, poly[:1]])
        ax.fill(*closed.T, color="white" if k == 0 else "0.85", zorder=0)
        ax.plot(*closed.T, color="black", lw=1.5 if k == 0 else 1.0, zorder=1)


def draw_room_figure(room_name: str, rooms: str, spec: DatasetSpec, seed: int, out: Path | None) -> Path:
    """Simulate one test-style run of a room twice (no corruption / the spec's test corruption) and draw it.

    Both runs use the same random streams, so they differ only by the corruption.

    Returns
    -------
    Path
        The PNG written (``ROOM.png`` by default).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    room, room_set = find_room(room_name, rooms)
    index = next(i for i, r in enumerate(room_set) if r is room)
    model = RoomModel(room, spec.exploration.robot_radius_m)
    keys = stream_keys(seed, SPLIT_IDS["test"], index, 0)
    cases = [("no corruption", Corruption()), ("test corruption", spec.test_corruption)]
    fig, axes = plt.subplots(2, 2, figsize=(11, 9.5), gridspec_kw={"width_ratios": [1.25, 1]})
    bx = np.ptp(room.boundary, axis=0)
    lo = room.boundary.min(axis=0) - 0.08 * bx.max()
    hi = room.boundary.max(axis=0) + 0.08 * bx.max()
    for row, (label, corruption) in enumerate(cases):
        run = simulate_run(model, keys, corruption, spec)
        _draw_room(axes[row, 0], room)
        draw_run_panels(axes[row], run, label, corruption, (lo[0], hi[0]), (lo[1], hi[1]), legend=row == 0)
        axes[row, 1].set_xlabel("x (m)")
        axes[row, 1].set_ylabel("y (m)")
    fig.suptitle(f"room {room.name!r} (seed {seed}, sonar {spec.sonar.transducers} x {spec.sonar.beam_deg:g}° cone)")
    fig.tight_layout()
    # the default name comes from the room's name, made a plain file name in the current folder
    path = Path(out) if out is not None else Path(safe_file_name(room.name, ".png"))
    atomic_write(path, lambda f: fig.savefig(f, dpi=110, format="png"), root=path.parent if out is not None else Path.cwd())
    plt.close(fig)
    return path


def draw_run_panels(axes_row, run: SimulatedRun, label: str, corruption: Corruption,
                    xlim: tuple[float, float], ylim: tuple[float, float], legend: bool) -> None:
    """One row of a room figure, after its walls are drawn on ``axes_row[0]``.

    Left: the mapped points, the true and dead-reckoned trajectories (in the true frame), the
    start and the end of the south-west leg; right: the gross-shifted 29 x 29 character.
    """
    ax = axes_row[0]
    pts = to_true_frame(run, run.points)
    ax.scatter(*pts.T, s=2, color="tab:blue", alpha=0.5, lw=0, label="mapped points", zorder=2)
    ax.plot(*run.poses_true[:, :2].T, color="tab:green", lw=1.2, label="true trajectory", zorder=3)
    ax.plot(*to_true_frame(run, run.poses_dr[:, :2]).T, color="tab:red", lw=1.2, ls="--", label="dead reckoning", zorder=3)
    ax.plot(*run.poses_true[0, :2], "o", color="black", ms=5, zorder=4, label="start")
    ax.plot(*run.poses_true[run.sw_firing, :2], "v", color="tab:purple", ms=7, zorder=4, label="south-west leg end")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    title = f"C_s = {corruption.sonar:g}, C_r = {corruption.rotation_deg:g}°, C_t = {corruption.translation:g}"
    ax.set_title(f"{label}: {title}\n{len(run.points)} points, {len(run.poses_true)} firings", fontsize=10)
    if legend:
        ax.legend(loc="upper right", fontsize=7, framealpha=0.9, markerscale=2)
    image, dropped = room_character(run.points)
    ax = axes_row[1]
    ax.imshow(image, origin="lower", cmap="Greys", extent=(0, SPACE_WIDTH_M, 0, SPACE_HEIGHT_M), interpolation="nearest")
    ax.set_xticks(np.linspace(0, SPACE_WIDTH_M, IMAGE_SHAPE[1] + 1), minor=True)
    ax.set_yticks(np.linspace(0, SPACE_HEIGHT_M, IMAGE_SHAPE[0] + 1), minor=True)
    ax.grid(which="minor", color="0.85", lw=0.4)
    ax.set_title(f"29 x 29 character (gross shifted): {int(image.sum())} pixels lit, {dropped} dropped", fontsize=10)
