"""One RGB-D frame -> table plane, object hypotheses and the hand (the paper's Section II-A).

Steps: fill depth holes (joint bilateral, ``depth``), fit the table plane on every 8th pixel
(every 16th at 640x480, ``plane``), keep pixels standing above the plane inside the table's image
region, find the hand as the largest skin region (``skin``), and cut the hand and every depth
discontinuity out of the above-plane mask before splitting it into connected regions (what
lies on a plate, bread on a dish, is split from it by height, ``_split_plates``). Only the
hand blob is removed, never all skin-coloured pixels, so reddish objects survive; the
discontinuity cut separates an object from an arm in front of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from procmem import messages
from procmem.core.depth import depth_edges, fill_holes, height_steps
from procmem.core.plane import Intrinsics, Plane, fit_plane, heights, rays, sample_points
from procmem.core.skin import Blob, SkinHistogram, largest_blob, skin_rule
from procmem.errors import SchemaError
from procmem.frames import bgr_of, frame_arrays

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


def _angle(mask: np.ndarray) -> float:
    """Major-axis orientation in degrees in [-90, 90), x to the right, y down."""
    m = cv2.moments(mask.astype(np.uint8), binaryImage=True)
    theta = 0.5 * np.degrees(np.arctan2(2.0 * m["mu11"], m["mu20"] - m["mu02"]))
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
    m = mask  # the region's mask inside its box
    z = depth[sl]
    valid = m & (z > 0)
    if valid.any():
        xn, yn = rays(depth.shape[0], depth.shape[1], intr)
        zs = z[valid]
        centroid = [
            float(np.dot(xn[sl][valid], zs)) / len(zs),
            float(np.dot(yn[sl][valid], zs)) / len(zs),
            float(zs.mean()),
        ]
        top = float(h[sl][valid].max()) - base
    else:
        centroid, top = [0.0, 0.0, 0.0], 0.0
    patch = cv2.resize(grey[sl], (PATCH, PATCH), interpolation=cv2.INTER_AREA)
    return Region(box=box, area=area, centroid=centroid, height=top, angle=_angle(m), patch=patch, mask=m)


def _table_region(h: np.ndarray, threshold: float, stride: int) -> np.ndarray:
    """Image region of the table: the convex hull of its inlier pixels on the sampling grid."""
    ys, xs = np.nonzero(np.abs(h[stride // 2 :: stride, stride // 2 :: stride]) < threshold)
    hull = np.zeros(h.shape, np.uint8)
    if len(xs) >= 3:
        pts = (np.stack([xs, ys], axis=1) * stride + stride // 2).astype(np.int32)
        cv2.fillConvexPoly(hull, cv2.convexHull(pts), 1)
    return hull.astype(bool)


def _arm_labels(
    labels: np.ndarray, stats: np.ndarray, ring: np.ndarray | None, h: np.ndarray, floating: float
) -> set[int]:
    """Components that touch the image border and either the hand or nothing below ``floating``
    metres above the table: pieces of the sleeve or forearm (objects stand on the table)."""
    height, width = labels.shape
    x, y, w, hh = stats[:, 0], stats[:, 1], stats[:, 2], stats[:, 3]
    m = 10 * max(1, round(width / 320))  # the table hull is traced on the sampling grid
    border = np.flatnonzero((x <= m) | (y <= m) | (x + w >= width - m) | (y + hh >= height - m))
    touching = set(np.unique(labels[ring]).tolist()) if ring is not None else set()
    arm = set()
    for k in border[border > 0]:
        sl = (slice(y[k], y[k] + hh[k]), slice(x[k], x[k] + w[k]))
        if k in touching or h[sl][labels[sl] == k].min() > floating:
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
    ys, xs = np.nonzero(local)
    xs, ys = xs + bx, ys + by
    m = 3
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


def _nested_groups(
    stats: np.ndarray, order: list[int], labels: np.ndarray, h: np.ndarray, inside: float = 0.8
) -> list[list[int]]:
    """Components grouped with the larger one whose box holds ``inside`` of theirs and that rises
    above them (largest first).

    A depth cut also splits an object from its own far parts (the inside of a pot or cup seen
    through its opening): such a part lies within the object's box and below its rim, so it is
    merged back. Something lying on a larger object (bread on a dish) rises above it and stays.
    """

    def top(k: int) -> float:
        x, y, w, hh = stats[k, :4]
        window = (slice(y, y + hh), slice(x, x + w))
        return float(h[window][labels[window] == k].max())

    groups: list[list[int]] = []
    tops: dict[int, float] = {}  # computed only for components that need comparing
    for k in order:
        x, y, w, hh = stats[k, :4]
        for g in groups:
            gx, gy, gw, gh = stats[g[0], :4]
            iw = min(x + w, gx + gw) - max(x, gx)
            ih = min(y + hh, gy + gh) - max(y, gy)
            if iw > 0 and ih > 0 and iw * ih >= inside * w * hh:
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
    for k in ks:
        x, y, w, hh, area = stats[k, :5]
        if area < 2 * min_area:  # half of it flat and min_area above
            continue
        sl = (slice(y, y + hh), slice(x, x + w))
        own = labels[sl] == k
        hk = h[sl][own]
        low = hk[hk <= params.plate]
        if 2 * len(low) < len(hk):
            continue
        base = float(np.median(low))
        if 2 * np.count_nonzero(np.abs(hk - base) <= band) < len(hk):
            continue
        if np.count_nonzero(hk > base + params.step) < min_area:
            continue
        above = own & (h[sl] > base + band)
        on = cv2.morphologyEx(above.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)).astype(bool)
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
    height, width = depth_m.shape
    scale = max(1, round(width / 320))
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    depth = fill_holes(depth_m, grey, radius=params.fill_radius)
    plane = fit_plane(sample_points(depth, intr, params.stride * scale), threshold=params.plane_threshold)
    if plane is None:
        return Segmentation(status="no_plane")
    h = heights(depth, plane, intr)
    above = (h > params.min_height) & (h < params.max_height)
    above &= _table_region(h, 2 * params.plane_threshold, params.stride * scale)
    cut = depth_edges(depth) | height_steps(h, params.step)
    area_scale = scale * scale
    skin_mask = skin.mask(bgr) if skin is not None else skin_rule(bgr)
    skin_mask[cut | ~(h > params.min_height)] = 0  # a hand is above the table; wooden tabletops are not
    blob = largest_blob(skin_mask, min_area=params.hand_min_area * area_scale)
    hand, ring = None, None
    if blob is not None:
        box, local = _hand_part(blob, depth, intr, params.hand_length)
        hand = _region(local, box, int(local.sum()), depth, h, grey, intr)
        k = 2 * params.hand_margin * scale + 1
        hand_u8 = blob.mask.astype(np.uint8)
        cut |= cv2.dilate(hand_u8, np.ones((k, k), np.uint8)).astype(bool)
        ring = cv2.dilate(hand_u8, np.ones((k + 4 * scale, k + 4 * scale), np.uint8)).astype(bool)
    mask = (above & ~cut).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
    arm = _arm_labels(labels, stats, ring, h, params.floating)
    ks = [k for k in range(1, n) if k not in arm]
    stats, bases = _split_plates(labels, stats, ks, h, params, params.min_area * scale * scale)
    order = [k for k in np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1 if k not in arm]
    objects = []
    for group in _nested_groups(stats, order, labels, h):
        x0, y0 = stats[group, 0].min(), stats[group, 1].min()
        x1, y1 = (stats[group, 0] + stats[group, 2]).max(), (stats[group, 1] + stats[group, 3]).max()
        area = int(stats[group, 4].sum())
        if area < params.min_area * area_scale:
            continue
        window = labels[y0:y1, x0:x1]
        local = window == group[0] if len(group) == 1 else np.isin(window, group)
        box = [int(x0), int(y0), int(x1 - x0), int(y1 - y0)]
        base = bases.get(int(group[0]), 0.0)
        objects.append(_region(local, box, area, depth, h, grey, intr, base))
    objects.sort(key=lambda r: -r.area)
    return Segmentation(status="ok", plane=plane, objects=objects, hand=hand, above=above, heights=h)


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
        depth_m = depth_raw.astype(np.float32) * np.float32(1.0 / frame.depth_scale)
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
