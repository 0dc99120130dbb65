"""One RGB-D frame -> table plane, object hypotheses and the hand (the paper's Section II-A).

Steps: fill depth holes (joint bilateral, ``depth``), fit the table plane on every 8th pixel
(every 16th at 640x480, ``plane``), keep pixels standing above the plane inside the table's image
region, find the hand as the largest skin region (``skin``), and cut the hand and every depth
discontinuity out of the above-plane mask before splitting it into connected regions (what
lies on a plate, bread on a dish, is split from it by height; ``regions``). Only the
hand blob is removed, never all skin-coloured pixels, so reddish objects survive; the
discontinuity cut separates an object from an arm in front of it.

For speed the later steps work inside windows: the cuts and the skin rule inside the bounding
box of the pixels above the table, labelling inside the bounding box of each mask. The output is
the same as over whole images.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from procmem.core import regions
from procmem.core.depth import depth_edges, fill_holes, height_steps
from procmem.core.plane import Intrinsics, Plane, fit_plane, heights, sample_points
from procmem.core.regions import Region, RegionParams, Window, pixel_scale
from procmem.core.skin import Blob, SkinHistogram, even_window, largest_blob, skin_rule


@dataclass(frozen=True, slots=True)
class SegmentParams(RegionParams):
    """Thresholds in metres and pixel areas at 320x240 (areas scale with the image area); the
    region-splitting ones are ``RegionParams``'."""

    stride: int = 8
    plane_threshold: float = 0.01
    min_height: float = 0.008
    max_height: float = 0.6
    hand_min_area: int = 150
    hand_margin: int = 2
    fill_radius: int = 2
    hand_length: float = 0.13


BORDER = 3
"""Pixels from the image edge within which a skin region enters from the border (an arm, not a hand)."""
TIP_MIN_DEPTH = 0.1
"""Metres: the least depth the hand's length is projected at, so a tip without a good depth cannot
make the hand's radius in pixels blow up."""

Status = Literal["ok", "no_plane", "no_depth", "size_mismatch"]
"""Why a frame has no hypotheses, or ok; ``size_mismatch``: its images disagree with its size."""


@dataclass(slots=True)
class Segmentation:
    """Everything ``segment`` found; per-pixel ``heights`` and the ``above`` mask are kept for overlays."""

    status: Status
    plane: Plane | None = None
    objects: list[Region] = field(default_factory=list)
    hand: Region | None = None
    above: np.ndarray | None = None
    heights: np.ndarray | None = None


def _table_region(h: np.ndarray, threshold: float, stride: int, window: Window) -> np.ndarray:
    """Image region of the table inside ``window``: the convex hull of its inlier pixels on the
    sampling grid (drawn in the window only, which is all the caller looks at)."""
    inlier = np.abs(h[stride // 2 :: stride, stride // 2 :: stride]) < threshold
    hull = np.zeros(h[window].shape, np.uint8)
    if np.count_nonzero(inlier) < 3:
        return hull.view(bool)
    # the hull of each grid row's outermost inliers is the hull of them all, and much cheaper
    rows = np.flatnonzero(inlier.any(axis=1))
    left = inlier[rows].argmax(axis=1)
    right = inlier.shape[1] - 1 - inlier[rows, ::-1].argmax(axis=1)
    xs, ys = np.concatenate([left, right]), np.concatenate([rows, rows])
    pts = (np.stack([xs, ys], axis=1) * stride + stride // 2).astype(np.int32)
    origin = np.array([window[1].start, window[0].start], np.int32)
    cv2.fillConvexPoly(hull, cv2.convexHull(pts) - origin, 1)
    return hull.view(bool)


def _hand_part(
    blob: Blob, depth: np.ndarray, intr: Intrinsics, length: float
) -> tuple[list[int], np.ndarray]:
    """Box and box-local mask of the hand end of a skin region that enters from the image border.

    The tip is the region's pixel farthest from where it crosses the border; the hand is what
    lies within ``length`` metres (in the image, at the tip's depth) of the tip. Regions that do
    not touch the border are the hand already.
    """
    height, width = blob.mask.shape
    bx, by, bw, bh = blob.box
    local = blob.mask[by : by + bh, bx : bx + bw]
    m = BORDER
    if bx >= m and by >= m and bx + bw <= width - m and by + bh <= height - m:
        return blob.box, local  # the box keeps off the border
    xs, ys = cv2.findNonZero(local.view(np.uint8)).reshape(-1, 2).T + np.array([[bx], [by]], np.int32)
    on_edge = (xs < m) | (ys < m) | (xs >= width - m) | (ys >= height - m)
    if not on_edge.any():
        return blob.box, local
    entry_x, entry_y = xs[on_edge].mean(), ys[on_edge].mean()
    tip = int(np.argmax((xs - entry_x) ** 2 + (ys - entry_y) ** 2))
    z = float(depth[ys[tip], xs[tip]]) or float(np.median(depth[ys, xs]))
    radius = length * intr.fx / max(z, TIP_MIN_DEPTH)
    keep = (xs - xs[tip]) ** 2 + (ys - ys[tip]) ** 2 <= radius * radius
    xs, ys = xs[keep], ys[keep]
    box = [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]
    out = np.zeros((box[3], box[2]), bool)
    out[ys - box[1], xs - box[0]] = True
    return box, out


def _hand_zones(blob: Blob, inner: int, outer: int) -> tuple[np.ndarray, np.ndarray]:
    """The hand blob dilated by square kernels of sides ``inner`` (cut from the objects) and
    ``outer`` (the ring that marks objects touching the hand), computed around the blob only."""
    height, width = blob.mask.shape
    x, y, w, h = blob.box
    r = outer // 2 + 1
    x0, y0 = max(x - r, 0), max(y - r, 0)
    window = slice(y0, min(y + h + r, height)), slice(x0, min(x + w + r, width))
    hand = blob.mask[window].view(np.uint8)
    zones = []
    for side in (inner, outer):
        zone = np.zeros(blob.mask.shape, bool)
        zone[window] = cv2.dilate(hand, np.ones((side, side), np.uint8)).view(bool)
        zones.append(zone)
    return zones[0], zones[1]


def segment(
    bgr: np.ndarray,
    depth_m: np.ndarray,
    intr: Intrinsics,
    params: SegmentParams = SegmentParams(),
    skin: SkinHistogram | None = None,
) -> Segmentation:
    """Segment one frame; ``depth_m`` is float32 metres with 0 for no return."""
    if not (depth_m > 0).any():
        return Segmentation(status="no_depth")
    scale = pixel_scale(depth_m.shape[1])
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    depth = fill_holes(depth_m, grey, radius=params.fill_radius)
    plane = fit_plane(sample_points(depth, intr, params.stride * scale), threshold=params.plane_threshold)
    if plane is None:
        return Segmentation(status="no_plane")
    h = heights(depth, plane, intr)
    lifted = h > params.min_height
    # everything after this happens where something stands above the table: in the bounding
    # box of ``lifted``, grown by a pixel so that the cuts there see all their neighbours
    x, y, w, hh = cv2.boundingRect(lifted.view(np.uint8))
    near = even_window(x, y, w, hh, margin=1)
    hull = _table_region(h, 2 * params.plane_threshold, params.stride * scale, near)
    above = np.zeros(h.shape, bool)
    above[near] = lifted[near] & (h[near] < params.max_height) & hull
    free, skin_mask = _cuts_and_skin(bgr, depth, h, lifted, near, params.step, skin)
    area_scale = scale * scale
    blob = largest_blob(skin_mask, min_area=params.hand_min_area * area_scale, near=near)
    hand, ring = None, None
    if blob is not None:
        box, local = _hand_part(blob, depth, intr, params.hand_length)
        hand = regions.region(local, box, int(local.sum()), depth, h, grey, intr)
        k = 2 * params.hand_margin * scale + 1
        margin, ring = _hand_zones(blob, k, k + 4 * scale)
        free &= ~margin[near]
    objects = regions.objects(above[near] & free, near, ring, depth, h, grey, intr, params)
    return Segmentation(status="ok", plane=plane, objects=objects, hand=hand, above=above, heights=h)


def _cuts_and_skin(
    bgr: np.ndarray,
    depth: np.ndarray,
    h: np.ndarray,
    lifted: np.ndarray,
    near: Window,
    step: float,
    skin: SkinHistogram | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels of window ``near`` on no depth or height cut (``free``, window-sized), and the
    image-sized uint8 skin mask of lifted, free pixels.

    Both matter only where something stands above the table (a hand is above it; wooden
    tabletops are not), so they are computed inside ``near``, the bounding box of ``lifted``.
    """
    free = ~(depth_edges(depth[near]) | height_steps(h[near], step))
    skin_near = skin.mask(bgr[near]) if skin is not None else skin_rule(bgr[near])
    skin_near *= lifted[near] & free
    skin_mask = np.zeros(h.shape, np.uint8)
    skin_mask[near] = skin_near
    return free, skin_mask
