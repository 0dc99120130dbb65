"""One RGB-D frame -> table plane, object hypotheses and the hand (the paper's Section II-A).

Steps: fill depth holes (joint bilateral, ``depth``), fit the table plane on every 8th pixel
(every 16th at 640x480, ``plane``), keep pixels standing above the plane inside the table's image
region, find the hand as the largest skin region (``skin``), and cut the hand and every depth
discontinuity out of the above-plane mask before splitting it into connected regions (what
lies on a plate, bread on a dish, is split from it by height, ``_split_plates``). Only the
hand blob is removed, never all skin-coloured pixels, so reddish objects survive; the
discontinuity cut separates an object from an arm in front of it.

For speed the later steps work inside windows: the cuts and the skin rule inside the bounding
box of the pixels above the table, labelling inside the bounding box of each mask. The output is
the same as over whole images.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from procmem import messages
from procmem.core.depth import depth_edges, fill_holes, height_steps
from procmem.core.plane import Intrinsics, Plane, fit_plane, heights, rays, sample_points
from procmem.core.skin import SQUARE3, Blob, SkinHistogram, even_window, largest_blob, skin_rule
from procmem.errors import SchemaError
from procmem.frames import bgr_of, frame_arrays

Window = tuple[slice, slice]
"""Rows and columns of an image window."""

PATCH = 32
"""Side of the grey patch every hypothesis carries (the paper reshapes boxes to 32x32)."""


@dataclass(frozen=True, slots=True)
class SegmentParams:
    """Thresholds in metres and pixel areas at 320x240 (areas scale with the image area)."""

    stride: int = 8
    plane_threshold: float = 0.01
    min_height: float = 0.008
    max_height: float = 0.6
    min_area: int = 60
    hand_min_area: int = 150
    hand_margin: int = 2
    fill_radius: int = 2
    floating: float = 0.04
    hand_length: float = 0.13
    step: float = 0.012
    plate: float = 0.03


@dataclass(frozen=True, slots=True)
class Region:
    """A hypothesis in array form; ``mask`` is its boolean mask inside ``box``."""

    box: list[int]
    area: int
    centroid: list[float]
    height: float
    angle: float
    patch: np.ndarray
    mask: np.ndarray


@dataclass(slots=True)
class Segmentation:
    """Everything ``segment`` found; per-pixel ``heights`` and the ``above`` mask are kept for overlays."""

    status: messages.HypothesesStatus
    plane: Plane | None = None
    objects: list[Region] = field(default_factory=list)
    hand: Region | None = None
    above: np.ndarray | None = None
    heights: np.ndarray | None = None


def _scale(width: int) -> int:
    """Pixel lengths scale with the image width (parameters are for 320 pixels)."""
    return max(1, round(width / 320))


def _angle(mask: np.ndarray) -> float:
    """Major-axis orientation in degrees in [-90, 90), x to the right, y down."""
    m = cv2.moments(mask.view(np.uint8))  # 0/1 pixels: the binary moments, by a faster path
    theta = 0.5 * math.degrees(math.atan2(2.0 * m["mu11"], m["mu20"] - m["mu02"]))  # numpy's, cheaper
    return float(theta - 180.0 if theta >= 90.0 else theta)


def _region(
    mask: np.ndarray,
    box: list[int],
    area: int,
    depth: np.ndarray,
    h: np.ndarray,
    grey: np.ndarray,
    intr: Intrinsics,
    base: float = 0.0,
) -> Region:
    """``base``: the height of the surface the region rests on (0 for the table, a plate's top)."""
    x, y, w, hh = box
    sl = (slice(y, y + hh), slice(x, x + w))
    m = mask  # the region's mask inside its box: pixels above the table, so all with depth
    if area:
        # the rays' x/z depends on the column only and y/z on the row only, so the centroid
        # comes from the masked depth's column and row sums (no gathers of the mask's pixels)
        xn, yn = rays(depth.shape[0], depth.shape[1], intr)
        zm = depth[sl] * m
        columns, rows = np.add.reduce(zm, axis=0), np.add.reduce(zm, axis=1)
        centroid = [
            float(np.dot(columns, xn[0, x : x + w])) / area,
            float(np.dot(rows, yn[y : y + hh, 0])) / area,
            float(np.float32(float(np.add.reduce(columns)) / area)),
        ]
        top = cv2.minMaxLoc(h[sl], m.view(np.uint8))[1] - base
    else:
        centroid, top = [0.0, 0.0, 0.0], 0.0
    patch = cv2.resize(grey[sl], (PATCH, PATCH), interpolation=cv2.INTER_AREA)
    return Region(box=box, area=area, centroid=centroid, height=top, angle=_angle(m), patch=patch, mask=m)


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


def _arm_labels(
    labels: np.ndarray,
    stats: np.ndarray,
    ring: np.ndarray | None,
    h: np.ndarray,
    floating: float,
    window: Window,
    shape: tuple[int, ...],
) -> set[int]:
    """Components that touch the image border and either the hand or nothing below ``floating``
    metres above the table: pieces of the sleeve or forearm (objects stand on the table).

    ``labels``, ``stats``, ``ring`` and ``h`` are inside ``window`` of an image of ``shape``.
    """
    height, width = shape[:2]
    x, y, w, hh = stats[:, 0], stats[:, 1], stats[:, 2], stats[:, 3]
    gx, gy = x + window[1].start, y + window[0].start
    m = 10 * _scale(width)  # the table hull is traced on the sampling grid
    border = np.flatnonzero((gx <= m) | (gy <= m) | (gx + w >= width - m) | (gy + hh >= height - m))
    touching = set()
    if ring is not None:
        rx, ry, rw, rh = cv2.boundingRect(ring.view(np.uint8))
        near = (slice(ry, ry + rh), slice(rx, rx + rw))
        touching = set(np.flatnonzero(np.bincount(labels[near][ring[near]], minlength=1)).tolist())
    arm = set()
    for k in border[border > 0]:
        sl = (slice(y[k], y[k] + hh[k]), slice(x[k], x[k] + w[k]))
        if k in touching or cv2.minMaxLoc(h[sl], (labels[sl] == k).view(np.uint8))[0] > floating:
            arm.add(int(k))
    return arm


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
    m = 3
    if bx >= m and by >= m and bx + bw <= width - m and by + bh <= height - m:
        return blob.box, local  # the box keeps off the border
    xs, ys = cv2.findNonZero(local.view(np.uint8)).reshape(-1, 2).T + np.array([[bx], [by]], np.int32)
    on_edge = (xs < m) | (ys < m) | (xs >= width - m) | (ys >= height - m)
    if not on_edge.any():
        return blob.box, local
    entry_x, entry_y = xs[on_edge].mean(), ys[on_edge].mean()
    tip = int(np.argmax((xs - entry_x) ** 2 + (ys - entry_y) ** 2))
    z = float(depth[ys[tip], xs[tip]]) or float(np.median(depth[ys, xs]))
    radius = length * intr.fx / max(z, 0.1)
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


def _nested_groups(
    stats: np.ndarray, order: list[int], labels: np.ndarray, h: np.ndarray, inside: float = 0.8
) -> list[list[int]]:
    """Components grouped with the larger one whose box holds ``inside`` of theirs and that rises
    above them (largest first).

    A depth cut also splits an object from its own far parts (the inside of a pot or cup seen
    through its opening): such a part lies within the object's box and below its rim, so it is
    merged back. Something lying on a larger object (bread on a dish) rises above it and stays.
    """

    boxes = stats[:, :4].tolist()  # plain ints: numpy scalars are slow in this loop

    def top(k: int) -> float:
        x, y, w, hh = boxes[k]
        window = (slice(y, y + hh), slice(x, x + w))
        return cv2.minMaxLoc(h[window], (labels[window] == k).view(np.uint8))[1]

    groups: list[list[int]] = []
    tops: dict[int, float] = {}  # computed only for components that need comparing
    for k in order:
        x, y, w, hh = boxes[k]
        x1, y1 = x + w, y + hh
        for g in groups:
            gx, gy, gw, gh = boxes[g[0]]
            gx1, gy1 = gx + gw, gy + gh
            if gx >= x1 or gy >= y1 or gx1 <= x or gy1 <= y:
                continue  # disjoint boxes (most pairs): no overlap to measure
            iw = (x1 if x1 < gx1 else gx1) - (x if x > gx else gx)
            ih = (y1 if y1 < gy1 else gy1) - (y if y > gy else gy)
            if iw * ih >= inside * w * hh:
                for c in (k, g[0]):
                    if c not in tops:
                        tops[c] = top(c)
                if tops[k] < tops[g[0]]:
                    g.append(k)
                    break
        else:
            groups.append([k])
    return groups


def _split_plates(
    labels: np.ndarray, stats: np.ndarray, ks: list[int], h: np.ndarray, params: SegmentParams, min_area: int
) -> tuple[np.ndarray, dict[int, float]]:
    """Give what lies on a plate (bread on a dish) its own label; returns the stats, one row added
    per split (``labels`` is relabelled in place), and each new label's plate height.

    Something thin lying on a plate meets it in a visible side face whose height rises over a
    few pixels, so no single height step cuts it. A region counts as a plate carrying something
    when at least half of it is a flat surface (within ``step / 2``) at most ``plate`` metres above
    the table and ``min_area`` of it rises ``step`` above that surface; what stands more than
    ``step / 2`` above the surface (opened 3x3 against noise) is then one region, even where the
    hand splits it in pieces, and the plate keeps the rest. Its height is then measured from the
    plate's surface: bread on a dish is as tall as bread on the table.
    """
    band = params.step / 2
    rows = [stats]
    bases: dict[int, float] = {}
    # pixels at most ``plate`` above the table, counted per label in one pass: most regions
    # (anything taller than a plate) fail the first test below without a look at their pixels
    low_counts = np.bincount(labels[h <= params.plate], minlength=len(stats)).tolist()
    for k in ks:
        x, y, w, hh, area = stats[k, :5]
        if area < 2 * min_area or 2 * low_counts[k] < area:  # half of it flat and min_area above
            continue
        sl = (slice(y, y + hh), slice(x, x + w))
        own = labels[sl] == k
        hk = h[sl][own]
        base = float(np.median(hk[hk <= params.plate]))
        if 2 * np.count_nonzero(np.abs(hk - base) <= band) < len(hk):
            continue
        if np.count_nonzero(hk > base + params.step) < min_area:
            continue
        above = own & (h[sl] > base + band)
        on = cv2.morphologyEx(above.astype(np.uint8), cv2.MORPH_OPEN, SQUARE3).astype(bool)
        if np.count_nonzero(on) < min_area:
            continue
        window = labels[sl]
        window[above] = 0  # what the opening removed belongs to neither
        label = sum(len(r) for r in rows)
        window[on] = label
        bases[label] = base
        parts = []
        for m in (own & ~above, on):
            ys, xs = np.nonzero(m)
            parts.append([x + xs.min(), y + ys.min(), np.ptp(xs) + 1, np.ptp(ys) + 1, len(xs)])
        stats[k] = parts[0]
        rows.append(np.array(parts[1:], stats.dtype))
    return (np.vstack(rows) if len(rows) > 1 else stats), bases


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
    scale = _scale(depth_m.shape[1])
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
        hand = _region(local, box, int(local.sum()), depth, h, grey, intr)
        k = 2 * params.hand_margin * scale + 1
        margin, ring = _hand_zones(blob, k, k + 4 * scale)
        free &= ~margin[near]
    objects = _objects(above[near] & free, near, ring, depth, h, grey, intr, params)
    return Segmentation(status="ok", plane=plane, objects=objects, hand=hand, above=above, heights=h)


def _components(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Labels and statistics of ``cv2.connectedComponentsWithStats(mask, connectivity=4)`` for
    a 0/1 uint8 mask (background row: the whole mask), gathered from the set pixels only:
    OpenCV's statistics visit every pixel and cost three times the labelling of a sparse mask."""
    n, labels = cv2.connectedComponents(mask, connectivity=4)
    height, width = mask.shape
    stats = np.zeros((n, 5), np.int32)
    stats[0] = 0, 0, width, height, mask.size
    if n == 1:
        return labels, stats
    xs, ys = cv2.findNonZero(mask).reshape(-1, 2).T  # in raster order, like the boolean index
    lab = labels[mask.view(bool)]
    for axis, (pos, size) in enumerate(((xs, width), (ys, height))):
        counts = np.bincount(lab * size + pos, minlength=n * size).reshape(n, size)[1:]
        seen = counts > 0
        first = seen.argmax(axis=1)
        stats[1:, axis] = first
        stats[1:, 2 + axis] = size - seen[:, ::-1].argmax(axis=1) - first
    stats[1:, 4] = counts.sum(axis=1)
    stats[0, 4] -= len(lab)
    return labels, stats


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


def _objects(
    free: np.ndarray,
    near: Window,
    ring: np.ndarray | None,
    depth: np.ndarray,
    h: np.ndarray,
    grey: np.ndarray,
    intr: Intrinsics,
    params: SegmentParams,
) -> list[Region]:
    """Object regions (largest first) of the above-table, uncut mask ``free`` of window ``near``
    (nothing is set outside it): opened, split into 4-connected components, arm pieces dropped
    and nested parts grouped.

    All of it happens inside the bounding box of ``free``, grown by a pixel so that the 3x3
    opening there equals the opening of the whole image.
    """
    x, y, w, hh = cv2.boundingRect(free.view(np.uint8))
    window = even_window(x + near[1].start, y + near[0].start, w, hh, margin=1)
    (ny, nx), (wy, wx) = (near[0].start, near[1].start), window  # ``window`` lies inside ``near``
    inner = free[wy.start - ny : wy.stop - ny, wx.start - nx : wx.stop - nx]
    mask = cv2.morphologyEx(inner.view(np.uint8), cv2.MORPH_OPEN, SQUARE3)
    labels, stats = _components(mask)
    hw = h[window]
    arm = _arm_labels(
        labels, stats, None if ring is None else ring[window], hw, params.floating, window, h.shape
    )
    min_area = params.min_area * _scale(h.shape[1]) ** 2
    ks = [k for k in range(1, len(stats)) if k not in arm]
    stats, bases = _split_plates(labels, stats, ks, hw, params, min_area)
    order = [k for k in np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1 if k not in arm]
    oy, ox = window[0].start, window[1].start
    rows = stats.tolist()  # plain ints: cheaper than numpy scalars for a few boxes
    objects = []
    for group in _nested_groups(stats, order, labels, hw):
        if len(group) == 1:  # most regions: no generator expressions needed
            x0, y0, w, hh, area = rows[group[0]]
            x1, y1 = x0 + w, y0 + hh
        else:
            area = sum(rows[k][4] for k in group)
            x0, y0 = min(rows[k][0] for k in group), min(rows[k][1] for k in group)
            x1 = max(rows[k][0] + rows[k][2] for k in group)
            y1 = max(rows[k][1] + rows[k][3] for k in group)
        if area < min_area:
            continue
        part = labels[y0:y1, x0:x1]
        local = part == group[0] if len(group) == 1 else np.isin(part, group)
        box = [x0 + ox, y0 + oy, x1 - x0, y1 - y0]
        objects.append(_region(local, box, area, depth, h, grey, intr, bases.get(group[0], 0.0)))
    objects.sort(key=lambda r: -r.area)
    return objects


def _hypothesis(r: Region) -> messages.Hypothesis:
    return messages.Hypothesis(
        box=r.box,
        area=r.area,
        centroid=r.centroid,
        height=r.height,
        angle=r.angle,
        patch=np.ascontiguousarray(r.patch, np.uint8).tobytes(),
    )


def segment_frame(
    frame: messages.Frame, params: SegmentParams = SegmentParams(), skin: SkinHistogram | None = None
) -> tuple[messages.Hypotheses, Segmentation]:
    """A Frame's Hypotheses message (and the arrays behind it); bad frames get a status, not an error."""
    try:
        color, depth_raw = frame_arrays(frame)
    except SchemaError:
        seg = Segmentation(status="size_mismatch")
    else:
        depth_m = np.multiply(depth_raw, np.float32(1.0 / frame.depth_scale), dtype=np.float32)
        seg = segment(
            np.ascontiguousarray(bgr_of(frame, color)),
            depth_m,
            Intrinsics(frame.fx, frame.fy, frame.cx, frame.cy),
            params,
            skin,
        )
    msg = messages.Hypotheses(
        seq=frame.seq,
        stamp_ns=frame.stamp_ns,
        frame_id=frame.frame_id,
        width=frame.width,
        height=frame.height,
        status=seg.status,
        plane=seg.plane.coefficients() if seg.plane is not None else None,
        inlier_fraction=seg.plane.inlier_fraction if seg.plane is not None else 0.0,
        objects=[_hypothesis(r) for r in seg.objects],
        hand=_hypothesis(seg.hand) if seg.hand is not None else None,
    )
    return msg, seg
