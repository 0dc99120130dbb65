"""The table: chosen among the planes in view, and its extent (where objects may stand).

The largest plane in view is often not the table (the floor around a small table, the wall
behind it), so ``find_table`` takes up to ``TableParams.max_planes`` planes in turn (each from the
points the earlier ones left) and chooses by what a tabletop is: horizontal (facing against
gravity when the camera knows it, otherwise up the image of an upright camera), the largest
connected inlier region among those (a floor is cut into pieces by the table and what stands on
it), unless a parallel plane nearer the camera has half that region or more (the tabletop above
a floor). Objects stand on the table: ``Extent`` is the convex hull of its inlier region in the
plane's own coordinates, and ``inside`` marks the pixels whose point lies over it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from procmem.core.plane import Intrinsics, Plane, fit_plane, rays


@dataclass(frozen=True, slots=True)
class TableParams:
    """How the table is chosen among the planes in view (angles in degrees, shares of the sampled points)."""

    max_planes: int = 3
    min_support: float = 0.05
    """A plane's largest connected inlier region must hold this share of the sampled points."""
    max_tilt: float = 20.0
    """With gravity known: the table's normal is within this of straight up."""
    upright: float = 0.05
    """Without gravity: the table's normal points up the image (-y) by at least this much (an
    upright camera, pitched down by any angle, sees every vertical surface with y >= 0)."""
    parallel: float = 10.0
    nearer_share: float = 0.5
    """A parallel plane nearer the camera wins with at least this share of the chosen one's region."""
    nearer_by: float = 0.1
    """... and at least this many metres nearer (a tabletop over a floor, not a plane's noise)."""


@dataclass(frozen=True, slots=True)
class Candidate:
    """One plane in view and its largest 8-connected inlier region on the sampling grid."""

    plane: Plane
    region: np.ndarray
    """Boolean sampling-grid mask of the region."""
    support: float
    """Region pixels / sampled points."""


def _region(inliers: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """The largest 8-connected region of the grid pixels marked in ``inliers`` (over ``valid``'s
    set pixels, in raster order)."""
    grid = np.zeros(valid.shape, np.uint8)
    grid[valid] = inliers
    n, labels, stats, _ = cv2.connectedComponentsWithStats(grid, connectivity=8)
    if n <= 1:
        return np.zeros(valid.shape, bool)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def _facing_up(plane: Plane, gravity: np.ndarray | None, params: TableParams) -> bool:
    if gravity is not None:
        return float(-(plane.normal @ gravity)) >= math.cos(math.radians(params.max_tilt))
    return float(-plane.normal[1]) >= params.upright


def find_table(
    points: np.ndarray,
    valid: np.ndarray,
    *,
    threshold: float,
    gravity: np.ndarray | None = None,
    params: TableParams = TableParams(),
    seed: int = 0,
) -> tuple[Candidate | None, list[Candidate]]:
    """(the table, every plane considered) from the sampled points of a frame (``sample_grid``);
    ``gravity``: unit vector in the camera frame, or None.

    Planes are taken in turn from the points the earlier ones left, until ``max_planes``, until no
    plane holds ``min_support`` of the points, or until too few points are left for a later plane
    to be chosen (fewer than ``nearer_share`` of the best table's region).
    """
    n = len(points)
    min_count = max(3, math.ceil(params.min_support * n))
    left = np.arange(n)
    found: list[Candidate] = []
    best: Candidate | None = None
    while len(found) < params.max_planes and len(left) >= min_count:
        if best is not None and len(left) < params.nearer_share * best.support * n:
            break
        rest = points[left] if len(left) < n else points
        plane = fit_plane(rest, threshold=threshold, min_inlier_fraction=0.0, min_count=min_count, seed=seed)
        if plane is None:
            break
        inliers = np.abs(rest @ plane.normal + plane.d) < threshold
        mark = np.zeros(n, bool)
        mark[left[inliers]] = True
        region = _region(mark, valid)
        support = float(np.count_nonzero(region)) / n
        if support < params.min_support:
            break
        candidate = Candidate(plane, region, support)
        found.append(candidate)
        if _facing_up(plane, gravity, params) and (best is None or support > best.support):
            best = candidate
        left = left[~inliers]
    if best is None:
        return None, found
    cos_parallel = math.cos(math.radians(params.parallel))
    nearer = [
        c
        for c in found
        if c is not best
        and float(c.plane.normal @ best.plane.normal) >= cos_parallel
        and c.support >= params.nearer_share * best.support
        and c.plane.d <= best.plane.d - params.nearer_by
    ]
    return (min(nearer, key=lambda c: c.plane.d) if nearer else best), found


EXTENT_CELL = 0.01
"""Metres per cell of the extent's raster."""
EXTENT_MARGIN = 0.03
"""The extent reaches this far beyond the hull of the sampled table points (the sampling grid
is several centimetres coarse, and an object at the edge stands partly over it)."""


@dataclass(frozen=True, slots=True)
class Extent:
    """The table's footprint: the convex hull of its inlier region, grown by ``EXTENT_MARGIN``,
    rasterised in the plane's coordinates (``axes`` two orthonormal in-plane directions, cell
    (0, 0) at ``origin``)."""

    axes: np.ndarray
    origin: tuple[float, float]
    raster: np.ndarray
    """uint8 cells, 1 over the table."""


@functools.cache
def _disc(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def in_plane_axes(normal: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal directions in the plane: the camera's x direction projected onto it,
    and the normal's cross product with that (written out: ``np.cross`` costs 60 us a call)."""
    nx, ny, nz = (float(v) for v in normal)
    ex, ey, ez = 1.0 - nx * nx, -nx * ny, -nx * nz
    if math.hypot(ex, ey, ez) < 1e-6:  # a plane facing sideways
        ex, ey, ez = -nz * nx, -nz * ny, 1.0 - nz * nz
    norm = math.hypot(ex, ey, ez)
    ex, ey, ez = ex / norm, ey / norm, ez / norm
    return np.array([[ex, ey, ez], [ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex]])


def extent(table: Candidate, points: np.ndarray, valid: np.ndarray) -> Extent:
    """The footprint of ``table`` from the sampled points (``sample_grid``) of its region."""
    axes = in_plane_axes(table.plane.normal)
    uv = (points[table.region[valid]] @ axes.T).astype(np.float32)
    hull = cv2.convexHull(uv).reshape(-1, 2)
    low = hull.min(axis=0) - EXTENT_MARGIN
    cells = np.ceil((hull.max(axis=0) + EXTENT_MARGIN - low) / EXTENT_CELL).astype(int) + 1
    raster = np.zeros((cells[1], cells[0]), np.uint8)
    shift = 4  # sub-cell precision of the polygon's corners
    corners = np.rint((hull - low) / EXTENT_CELL * (1 << shift)).astype(np.int32)
    cv2.fillConvexPoly(raster, corners, 1, lineType=cv2.LINE_8, shift=shift)
    raster = cv2.dilate(raster, _disc(round(EXTENT_MARGIN / EXTENT_CELL)))
    return Extent(axes, (float(low[0]), float(low[1])), raster)


def inside(ext: Extent, depth: np.ndarray, intr: Intrinsics, window: tuple[slice, slice]) -> np.ndarray:
    """Boolean mask (``window``-sized) of the pixels whose 3-D point lies over the table's footprint
    (projected along the normal); pixels without depth are outside.

    A point's in-plane coordinates are its dot products with the axes, z (a x/z + b y/z + c), a
    row and a column term per axis as for the heights; the raster is then looked up by
    ``cv2.remap`` (nearest cell), which costs a fraction of a gather.
    """
    xn, yn = rays(depth.shape[0], depth.shape[1], intr)
    z = depth[window]
    rows, cols = window
    maps = []
    for axis, low in zip(ext.axes.astype(np.float32), ext.origin, strict=True):
        a, b, c = axis / np.float32(EXTENT_CELL)
        coordinate = (a * xn[:1, cols] + c) + b * yn[rows, :1]
        coordinate *= z
        coordinate -= np.float32(low / EXTENT_CELL)
        maps.append(coordinate)
    over = cv2.remap(
        ext.raster, maps[0], maps[1], cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0
    )
    return over.view(bool) & (z > 0)


def covers(ext: Extent, point: np.ndarray) -> bool:
    """Whether a 3-D point (camera frame, metres) lies over the table's footprint."""
    u, v = (ext.axes @ np.asarray(point, np.float64) - np.asarray(ext.origin)) / EXTENT_CELL
    col, row = int(round(u)), int(round(v))
    return 0 <= row < ext.raster.shape[0] and 0 <= col < ext.raster.shape[1] and bool(ext.raster[row, col])
