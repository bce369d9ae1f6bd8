"""Simulating on building maps: same kernels as the polygon rooms, doors, furniture, consistency."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from building_maps import RES, px, two_offices, write_building
from PIL import Image, ImageDraw

from gslbench.datasets.buildings.building import load_building
from gslbench.datasets.buildings.generate import generate_buildings
from gslbench.datasets.buildings.simulate import BuildingRoomModel
from gslbench.datasets.buildings.spec import BuildingsSpec
from gslbench.datasets.characters import digitize
from gslbench.datasets.errors import InputError
from gslbench.datasets.rooms import load_rooms
from gslbench.datasets.simulator.corruption import stream_keys
from gslbench.datasets.simulator.generate import RoomModel, simulate_run
from gslbench.datasets.simulator.robot import explore
from gslbench.datasets.simulator.sonar import N_SECTORS, RoomGeometry, cone_offsets, ring_offsets, ring_ranges
from gslbench.datasets.simulator.spec import DatasetSpec

SHARED = Path(__file__).resolve().parents[1] / ".." / "shared" / "buildings"


def _spec(folder: Path, **changes) -> BuildingsSpec:
    table = {"buildings": str(folder), "train_per_room": 2, "test_per_room": 2, **changes}
    return BuildingsSpec.from_mapping(table)


@pytest.fixture()
def offices(tmp_path) -> Path:
    rooms, occ = two_offices()
    furnished = occ.copy()
    furnished[px(3.5) : px(4.5), px(1.0) : px(3.0)] = 211  # a 2 m x 1 m table in room 1 (furnished.png grey)
    return write_building(tmp_path / "offices", rooms, occ, furnished)


def test_same_spec_same_dataset_and_doors_are_paired(offices):
    closed = generate_buildings(_spec(offices))
    again = generate_buildings(_spec(offices))
    assert np.array_equal(closed.points, again.points) and np.array_equal(closed.images, again.images)
    assert list(closed.rooms) == ["offices/room-01", "offices/room-02"]
    opened = generate_buildings(_spec(offices, doors="open"))
    # the robot explores the same room along the same trajectory: only what the sonar sees differs
    assert np.array_equal(closed.poses_true, opened.poses_true)
    assert not np.array_equal(closed.points, opened.points)
    mid_x = px(12.2) // 2 * RES
    for d, sees_through in ((closed, False), (opened, True)):
        room1 = np.flatnonzero(d.labels == 0)
        # beyond 2.5 m into room 2: a cone echo placed on its axis lands at most ~0.26 R off
        far = [np.any(d.points_true[d.offsets[i] : d.offsets[i + 1], 0] > mid_x + 2.5) for i in room1]
        assert any(far) == sees_through


def test_robot_stays_in_its_room_shrunk_by_its_radius(offices):
    b = load_building(offices)
    for doors in ("closed", "open"):
        for room in b.rooms:
            model = BuildingRoomModel(b, room, 0.25, doors)
            run = simulate_run(model, stream_keys(0, 0, 0, 0), DatasetSpec().train_corruption, DatasetSpec())
            x, y = run.poses_true[:, 0], run.poses_true[:, 1]
            # pixel centres of the room's floor, in metres: the robot's centre is >= 0.25 m inside
            rows, cols = np.nonzero(b.labels == room.label)
            floor = b.map.to_world(rows, cols)
            lo, hi = floor.min(0) - RES / 2, floor.max(0) + RES / 2
            assert np.all(x >= lo[0] + 0.25) and np.all(x <= hi[0] - 0.25)
            assert np.all(y >= lo[1] + 0.25) and np.all(y <= hi[1] - 0.25)


def test_drawn_furniture_only_in_test_sets(offices):
    plain = generate_buildings(_spec(offices))
    drawn = generate_buildings(_spec(offices, test_furniture="drawn"))
    train = plain.indices("train")
    assert np.array_equal(plain.points[: plain.offsets[len(train)]], drawn.points[: drawn.offsets[len(train)]])
    # the table covers x 1-3 m, y 0.7-1.7 m (rows 3.5-4.5 m from the north edge of a 5.2 m map)
    y_lo, y_hi = 5.2 - 4.5, 5.2 - 3.5
    for i in drawn.indices("test"):
        x, y = drawn.true_poses(i)[:, 0], drawn.true_poses(i)[:, 1]
        gap = np.hypot(np.maximum(0, np.maximum(1.0 - x, x - 3.0)), np.maximum(0, np.maximum(y_lo - y, y - y_hi)))
        assert np.all(gap >= 0.25)  # the robot drives around it
    b = load_building(offices)
    walls = BuildingRoomModel(b, b.rooms[0], 0.25, furnished=True).geometry.segs
    long_sides = (np.abs(walls[:, 1] - walls[:, 3]) < RES) & (np.minimum(np.abs(walls[:, 1] - y_lo), np.abs(walls[:, 1] - y_hi)) < RES)
    assert np.abs(walls[long_sides, 2] - walls[long_sides, 0]).sum() == pytest.approx(4.0, abs=0.2)  # the sonar sees them


def test_bad_options_refused(offices):
    with pytest.raises(InputError, match="doors = 'ajar'"):
        _spec(offices, doors="ajar")
    with pytest.raises(InputError, match="test_furniture = 'moved'"):
        _spec(offices, test_furniture="moved")
    with pytest.raises(InputError, match="unknown key 'rooms'"):
        _spec(offices, rooms="builtin")
    (offices / "furnished.png").unlink()
    with pytest.raises(InputError, match="furnished.png: missing"):
        generate_buildings(_spec(offices, test_furniture="drawn"))


def _rasterize(polygons: list[np.ndarray], origin: tuple[float, float], size_px: tuple[int, int]) -> np.ndarray:
    """A room's floor drawn at RES: boundary white, obstacles dark (pixel centres inside -> floor)."""
    w, h = size_px
    scale = 1 / RES
    img = Image.new("L", (w * 4, h * 4), 205)  # supersampled 4x, then a pixel is floor if its centre is
    draw = ImageDraw.Draw(img)

    def to_px(p):
        return [((x - origin[0]) * scale * 4, (h - (y - origin[1]) * scale) * 4) for x, y in p]

    draw.polygon(to_px(polygons[0]), fill=255)
    for ob in polygons[1:]:
        draw.polygon(to_px(ob), fill=0)
    big = np.array(img)
    return big[2::4, 2::4]


def test_polygon_room_rasterized_gives_the_same_characters(tmp_path):
    """A built-in room drawn at 5 cm: same poses, ranges within the grid's error, same characters."""
    spec = DatasetSpec()
    room = load_rooms()[2]  # lab-a: walls and furniture
    origin = (float(room.boundary[:, 0].min()) - 0.5, float(room.boundary[:, 1].min()) - 0.5)
    size = (int(np.ceil((np.ptp(room.boundary[:, 0]) + 1.0) / RES)), int(np.ceil((np.ptp(room.boundary[:, 1]) + 1.0) / RES)))
    image = _rasterize(room.polygons(), origin, size)
    folder = write_building(
        tmp_path / "raster", image,
        yaml_text=f"image: map.png\nresolution: {RES}\norigin: [{origin[0]}, {origin[1]}, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    b = load_building(folder, min_room_area_m2=2.0)
    assert len(b.rooms) == 1
    raster = BuildingRoomModel(b, b.rooms[0], spec.exploration.robot_radius_m)
    exact = RoomModel(room, spec.exploration.robot_radius_m)
    ring, cone = ring_offsets(24), cone_offsets(30.0, 7)
    diffs, pixel_diffs = [], []
    for k in range(6):
        sp = exact.space
        poses, poses_dr, _ = explore(sp.free, sp.cells, sp.x0, sp.y0, sp.cell, stream_keys(0, 0, 0, k), 8, 1.0, 0.5, 0.0, 0.0, 0.0)
        ranges = []
        for g in (exact.geometry, raster.geometry):
            r, _ = ring_ranges(poses, ring, cone, g.segs, g.normals, g.seg_vertex, g.verts, np.radians(40.0), 0.15, 10.7, N_SECTORS)
            ranges.append(r)
        both = ~np.isnan(ranges[0]) & ~np.isnan(ranges[1])
        assert both.sum() > 0.9 * (~np.isnan(ranges[0])).sum()  # the same readings echo
        diffs.append(np.abs(ranges[0] - ranges[1])[both])
        clouds = []
        for r in ranges:
            ok = ~np.isnan(r)
            f, i = np.nonzero(ok)
            a = poses[f, 2] + ring[i]
            clouds.append(np.column_stack([poses[f, 0] + r[ok] * np.cos(a), poses[f, 1] + r[ok] * np.sin(a)]))
        # one gross shift for both (a single point 5 cm further west would move a whole character)
        shift = np.minimum(clouds[0].min(0), clouds[1].min(0))
        images = [digitize(c - shift)[0] for c in clouds]
        pixel_diffs.append(np.count_nonzero(images[0] != images[1]) / max(1, np.count_nonzero(images[0])))
    d = np.concatenate(diffs)
    assert np.median(d) < RES and np.quantile(d, 0.9) < 2 * RES  # within the grid's error
    assert np.mean(pixel_diffs) < 0.1  # 29 x 29 characters: under 10 % of the set pixels differ
    # the raster free space is the polygon one up to a cell or so
    assert abs(len(raster.space.cells) - len(exact.space.cells)) < 0.1 * len(exact.space.cells)
    assert isinstance(raster.geometry, RoomGeometry)


@pytest.mark.slow
def test_one_shared_building_at_reduced_size():
    if not (SHARED / "Freiburg52" / "map.yaml").is_file():
        pytest.skip(f"shared building maps not found at {SHARED.resolve()} (../shared/buildings); nothing to test")
    spec = BuildingsSpec.from_mapping(
        {"buildings": str(SHARED), "select": ["Freiburg52"], "train_per_room": 2, "test_per_room": 1, "doors": "open", "test_furniture": "drawn"}
    )
    buildings = spec.load()
    assert len(buildings[0].rooms) == 9 and len(buildings[0].left_out) == 1  # the README's measured facts
    d = generate_buildings(spec)
    assert d.n_sets == 9 * 3 and list(d.rooms)[0] == "Freiburg52/room-01"
    assert all(d.offsets[i + 1] > d.offsets[i] + 100 for i in range(d.n_sets))  # every set mapped many points
    assert d.images.sum(axis=(1, 2)).min() > 20
