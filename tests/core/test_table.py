"""The table is the tabletop under the objects, not the largest plane: rendered floors and walls, and
real frames (HRT1, TUM) where the wall or the floor is the larger plane."""

from __future__ import annotations

import cv2
import numpy as np

from procmem.core.depth import fill_holes
from procmem.core.plane import Intrinsics, heights, sample_grid
from procmem.core.table import covers, extent, find_table, inside
from tests.conftest import FIXTURES
from tests.core.scenes import QVGA
from tests.images import imread

HRT1 = FIXTURES / "hrt1" / "task_1_4s"
HRT1_CAMERA = Intrinsics(574.0527954, 574.0527954, 319.5, 239.5)
TUM = FIXTURES / "tum"
PITCH = np.radians(35.0)
UP = np.array([0.0, -np.cos(PITCH), -np.sin(PITCH)])
"""World up in the camera frame of a camera pitched down by 35 degrees."""


def room(planes: list[tuple[np.ndarray, float, tuple[slice, slice]]]) -> np.ndarray:
    """Depth (metres) of a QVGA camera seeing each plane (unit normal towards the camera, offset d:
    n.x + d = 0) in its image window, later planes in front."""
    h, w = 240, 320
    xn = (np.arange(w) - QVGA.cx) / QVGA.fx
    yn = (np.arange(h) - QVGA.cy) / QVGA.fy
    depth = np.zeros((h, w), np.float32)
    for normal, d, window in planes:
        denom = normal[0] * xn[None, :] + normal[1] * yn[:, None] + normal[2]
        z = (-d / np.where(np.abs(denom) > 1e-9, denom, np.nan)).astype(np.float32)
        part = np.zeros((h, w), bool)
        part[window] = True
        depth = np.where(part & (z > 0), z, depth)
    return depth


def table_of(depth: np.ndarray, intr: Intrinsics = QVGA, gravity: np.ndarray | None = None) -> tuple:
    points, valid = sample_grid(depth, intr, 8 * max(1, round(depth.shape[1] / 320)))
    table, planes = find_table(points, valid, threshold=0.01, gravity=gravity)
    return table, planes, points, valid


EVERYWHERE = (slice(0, None), slice(0, None))
BAND = (slice(100, 170), slice(0, None))
"""A table across the view: the floor is seen in front of it and beyond it."""


def test_a_table_over_a_larger_floor_is_the_table() -> None:
    """The floor has more inliers than the tabletop, and its larger piece is larger than the
    tabletop, but the tabletop is parallel to it, 0.7 m nearer the camera and more than half as
    large: the table is chosen, with and without gravity."""
    depth = room([(UP, 1.4, EVERYWHERE), (UP, 0.7, BAND)])
    for gravity in (None, -UP):
        table, planes, _, _ = table_of(depth, gravity=gravity)
        assert table is not None and len(planes) == 2 and planes[0] is not table
        assert planes[0].support > table.support  # the floor's piece beyond the table
        assert abs(table.plane.d - 0.7) < 0.005 and table.plane.normal @ UP > 0.999


def test_a_wall_behind_the_table_is_not_the_table() -> None:
    """The wall behind holds most of the points; it faces the camera, not up (gravity knows; an
    upright camera sees every vertical surface with a normal at or below the image's horizon)."""
    wall = np.array([0.0, np.sin(PITCH), -np.cos(PITCH)])  # horizontal, towards the camera
    depth = room(
        [(wall, 2.0, (slice(0, None), slice(0, None))), (UP, 0.6, (slice(150, None), slice(40, 280)))]
    )
    for gravity in (None, -UP):
        table, planes, _, _ = table_of(depth, gravity=gravity)
        assert table is not None and planes[0].plane.normal @ wall > 0.999  # the wall came first
        assert abs(table.plane.d - 0.6) < 0.005 and table.plane.normal @ UP > 0.999
    # with no plane facing up there is no table
    only_wall = room([(wall, 2.0, EVERYWHERE)])
    assert table_of(only_wall)[0] is None and table_of(only_wall, gravity=-UP)[0] is None
    assert table_of(only_wall, gravity=-wall)[0] is not None  # it is level if gravity says so


def hrt1(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bgr, hole-filled depth in metres, gravity) of an HRT1 fixture frame."""
    bgr = imread(HRT1 / "rgb" / f"{name}.jpg")
    raw = imread(HRT1 / "depth" / f"{name}.png", cv2.IMREAD_UNCHANGED)
    depth = fill_holes(raw.astype(np.float32) / 1000, cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
    pose = np.load(HRT1 / "pose" / f"{name}.npz")["RT_camera"]
    return bgr, depth, -pose[2, :3]


def test_the_hrt1_table_not_the_window_wall_behind_it() -> None:
    """In HRT1 the wall with the window is the largest plane (about a fifth of the points)."""
    for name in ("000003", "000026"):
        _, depth, gravity = hrt1(name)
        for g in (gravity, None):
            table, planes, _, _ = table_of(depth, HRT1_CAMERA, g)
            assert table is not None and planes[0] is not table
            assert float(-table.plane.normal @ gravity) > 0.999  # level
            assert 0.57 < table.plane.d < 0.63  # the camera is 0.6 m above the tabletop


def test_the_tum_desk_not_the_floor() -> None:
    bgr = imread(TUM / "rgb" / "1311868164.363181.png")
    raw = imread(TUM / "depth" / "1311868164.373557.png", cv2.IMREAD_UNCHANGED)
    depth = fill_holes(raw.astype(np.float32) / 5000, cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
    table, planes, _, _ = table_of(depth, Intrinsics(520.9, 521.0, 325.1, 249.7))
    assert table is not None and len(planes) >= 2
    assert 0.75 < table.plane.d < 0.85 and table.plane.normal[1] < -0.8
    assert any(p.plane.d > table.plane.d + 0.5 for p in planes)  # the floor, farther below


def test_the_extent_is_the_tabletop_footprint_in_any_window() -> None:
    depth = room([(UP, 1.4, EVERYWHERE), (UP, 0.7, BAND)])
    table, _, points, valid = table_of(depth)
    footprint = extent(table, points, valid)
    whole = inside(footprint, depth, QVGA, EVERYWHERE)
    window = (slice(40, 230), slice(60, 300))
    assert np.array_equal(inside(footprint, depth, QVGA, window), whole[window])
    # over the tabletop, not over the floor beyond it (the floor seen past its near edge lies under it)
    assert whole[102:168, 4:316].all() and not whole[:95].any()
    # a point 30 cm above the table's centre is over it; one above the floor beside it is not
    h = heights(depth, table.plane, QVGA)
    centre = np.array([(160 - QVGA.cx) / QVGA.fx, (135 - QVGA.cy) / QVGA.fy, 1.0]) * depth[135, 160]
    assert abs(h[135, 160]) < 1e-3 and covers(footprint, centre + 0.3 * table.plane.normal)
    beside = np.array([(20 - QVGA.cx) / QVGA.fx, (20 - QVGA.cy) / QVGA.fy, 1.0]) * depth[20, 20]
    assert not covers(footprint, beside)
