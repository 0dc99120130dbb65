"""One RGB-D frame -> table plane, object hypotheses and the hand (the paper's Section II-A).

Steps: fill depth holes (joint bilateral, ``depth``), find the table among the planes fitted on
every 8th pixel (every 16th at 640x480, ``table``), keep pixels standing above the plane over the
table's extent and below a maximum height, find the hand as the largest skin region (``skin``), and cut the hand and every depth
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
from procmem.core.hand import HAND_CANDIDATES, Body, find_hand, structures, view_edge
from procmem.core.plane import Intrinsics, Plane, heights, sample_grid
from procmem.core.regions import Region, RegionParams, Window, pixel_scale
from procmem.core.skin import SkinHistogram, even_window, skin_blobs, skin_rule, square
from procmem.core.table import Candidate, Extent, extent, find_table, inside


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


Status = Literal["ok", "no_plane", "no_depth", "size_mismatch"]
"""Why a frame has no hypotheses, or ok; ``size_mismatch``: its images disagree with its size."""


@dataclass(slots=True)
class Segmentation:
    """Everything ``segment`` found; per-pixel ``heights`` and the ``above`` mask are kept for overlays."""

    status: Status
    plane: Plane | None = None
    planes: list[Candidate] = field(default_factory=list)
    """Every plane considered for the table (the table is one of them)."""
    extent: Extent | None = None
    """The table's footprint."""
    objects: list[Region] = field(default_factory=list)
    hand: Region | None = None
    above: np.ndarray | None = None
    heights: np.ndarray | None = None


def _grown(mask: np.ndarray, box: list[int], shape: tuple[int, ...], side: int) -> np.ndarray:
    """Image-sized boolean: ``mask`` (the box-local mask of ``box``) dilated by a square of
    ``side`` pixels, computed around the box only."""
    height, width = shape[:2]
    x, y, w, h = box
    r = side // 2 + 1
    x0, y0 = max(x - r, 0), max(y - r, 0)
    window = slice(y0, min(y + h + r, height)), slice(x0, min(x + w + r, width))
    local = np.zeros((window[0].stop - y0, window[1].stop - x0), np.uint8)
    local[y - y0 : y - y0 + h, x - x0 : x - x0 + w] = mask
    out = np.zeros(shape[:2], bool)
    out[window] = cv2.dilate(local, square(side)).view(bool)
    return out


def _box_slices(box: list[int]) -> Window:
    x, y, w, h = box
    return slice(y, y + h), slice(x, x + w)


def segment(
    bgr: np.ndarray,
    depth_m: np.ndarray,
    intr: Intrinsics,
    params: SegmentParams = SegmentParams(),
    skin: SkinHistogram | None = None,
    gravity: np.ndarray | None = None,
) -> Segmentation:
    """Segment one frame; ``depth_m`` is float32 metres with 0 for no return, ``gravity`` a unit
    vector in the camera frame when the camera knows it."""
    if not (depth_m > 0).any():
        return Segmentation(status="no_depth")
    scale = pixel_scale(depth_m.shape[1])
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    depth = fill_holes(depth_m, grey, radius=params.fill_radius)
    points, valid = sample_grid(depth, intr, params.stride * scale)
    table, planes = find_table(points, valid, threshold=params.plane_threshold, gravity=gravity)
    if table is None:
        return Segmentation(status="no_plane", planes=planes)
    plane = table.plane
    h = heights(depth, plane, intr)
    lifted = h > params.min_height
    # everything after this happens where something stands above the table: in the bounding
    # box of ``lifted``, grown by a pixel so that the cuts there see all their neighbours
    x, y, w, hh = cv2.boundingRect(lifted.view(np.uint8))
    near = even_window(x, y, w, hh, margin=1)
    footprint = extent(table, points, valid)
    space = inside(footprint, depth, intr, near) & (h[near] < params.max_height)
    above = np.zeros(h.shape, bool)
    above[near] = lifted[near] & space
    free, skin_mask = _cuts_and_skin(bgr, depth, h, lifted, near, params.step, skin)
    area_scale = scale * scale
    blobs = skin_blobs(
        skin_mask, min_area=params.hand_min_area * area_scale, near=near, limit=HAND_CANDIDATES
    )
    edge = view_edge(depth, near)
    body = Body(lifted[near] & free, space, h[near], near, depth, intr, edge)
    found = find_hand(blobs, body, depth, intr, params.hand_length)
    hand, ring = None, None
    if found is not None:
        hand = regions.region(found.mask, found.box, int(np.count_nonzero(found.mask)), depth, h, grey, intr)
        k = 2 * params.hand_margin * scale + 1
        ring = _grown(found.mask, found.box, h.shape, k + 4 * scale)
        free &= ~_grown(found.blob.mask[_box_slices(found.blob.box)], found.blob.box, h.shape, k)[near]
    surfaces = Body(lifted[near] & free, space, h[near], near, depth, intr, edge)
    movable = above[near] & free & ~structures(surfaces, ring)
    objects = regions.objects(movable, near, ring, depth, h, grey, intr, params)
    return Segmentation(
        status="ok",
        plane=plane,
        planes=planes,
        extent=footprint,
        objects=objects,
        hand=hand,
        above=above,
        heights=h,
    )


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
