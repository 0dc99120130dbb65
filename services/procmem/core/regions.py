"""Object regions of a segmented frame: connected components of the above-table mask, arm
pieces dropped, a plate's load split from it, nested parts grouped, and each region's
statistics (box, area, 3-D centroid, height, angle, grey patch).

``segment`` decides which pixels may belong to an object; this module turns them into
hypotheses. Everything works inside windows of the image (a region's box, the mask's bounding
box): that is what keeps ~8 regions a frame cheap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from procmem.core.descriptors import PATCH
from procmem.core.hypotheses import Hypothesis
from procmem.core.plane import Intrinsics, rays
from procmem.core.skin import SQUARE3, even_window

BORDER_MARGIN = 10
"""Pixels (at 320 px width, scaled with it) from the image edge within which a region touches the
border: the table hull is traced on the sampling grid, so an arm piece may stop short of the edge."""

Window = tuple[slice, slice]
"""Rows and columns of an image window."""


@dataclass(frozen=True, slots=True)
class RegionParams:
    """What splitting the above-table mask into regions needs (metres; areas at 320x240)."""

    min_area: int = 60
    floating: float = 0.04
    step: float = 0.012
    plate: float = 0.03


@dataclass(frozen=True, slots=True)
class Region(Hypothesis):
    """A hypothesis with its boolean ``mask`` inside ``box`` (for overlays and evaluation)."""

    mask: np.ndarray


def pixel_scale(width: int) -> int:
    """Pixel lengths scale with the image width (parameters are for 320 pixels)."""
    return max(1, round(width / 320))


def _angle(mask: np.ndarray) -> float:
    """Major-axis orientation in degrees in [-90, 90), x to the right, y down."""
    m = cv2.moments(mask.view(np.uint8))  # 0/1 pixels: the binary moments, by a faster path
    theta = 0.5 * math.degrees(math.atan2(2.0 * m["mu11"], m["mu20"] - m["mu02"]))  # numpy's, cheaper
    return float(theta - 180.0 if theta >= 90.0 else theta)


def region(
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


def _arm_labels(
    labels: np.ndarray,
    stats: np.ndarray,
    ring: np.ndarray | None,
    h: np.ndarray,
    floating: float,
    window: Window,
    shape: tuple[int, ...],
) -> set[int]:
    """Components that touch the image border, float (nothing below ``floating`` metres above
    the table) and do not touch the hand: pieces of the forearm cut off from the hand. Objects
    stand on the table, and one the hand carries touches the hand, even where it leaves the image
    (a bottle lifted past the top border).

    ``labels``, ``stats``, ``ring`` and ``h`` are inside ``window`` of an image of ``shape``.
    """
    height, width = shape[:2]
    x, y, w, hh = stats[:, 0], stats[:, 1], stats[:, 2], stats[:, 3]
    gx, gy = x + window[1].start, y + window[0].start
    m = BORDER_MARGIN * pixel_scale(width)
    border = np.flatnonzero((gx <= m) | (gy <= m) | (gx + w >= width - m) | (gy + hh >= height - m))
    touching = set()
    if ring is not None:
        rx, ry, rw, rh = cv2.boundingRect(ring.view(np.uint8))
        near = (slice(ry, ry + rh), slice(rx, rx + rw))
        touching = set(np.flatnonzero(np.bincount(labels[near][ring[near]], minlength=1)).tolist())
    arm = set()
    for k in border[border > 0]:
        sl = (slice(y[k], y[k] + hh[k]), slice(x[k], x[k] + w[k]))
        if k not in touching and cv2.minMaxLoc(h[sl], (labels[sl] == k).view(np.uint8))[0] > floating:
            arm.add(int(k))
    return arm


def _nested_groups(
    rows: list[list[int]], order: list[int], labels: np.ndarray, h: np.ndarray, inside: float = 0.8
) -> list[list[int]]:
    """Components grouped with the larger one whose box holds ``inside`` of theirs and that rises
    above them (largest first).

    A depth cut also splits an object from its own far parts (the inside of a pot or cup seen
    through its opening): such a part lies within the object's box and below its rim, so it is
    merged back. Something lying on a larger object (bread on a dish) rises above it and stays.
    ``rows`` are the components' statistics as plain ints (numpy scalars are slow in this loop).
    """

    def top(k: int) -> float:
        x, y, w, hh, _ = rows[k]
        window = (slice(y, y + hh), slice(x, x + w))
        return cv2.minMaxLoc(h[window], (labels[window] == k).view(np.uint8))[1]

    groups: list[list[int]] = []
    tops: dict[int, float] = {}  # computed only for components that need comparing
    for k in order:
        x, y, w, hh, _ = rows[k]
        x1, y1 = x + w, y + hh
        for g in groups:
            gx, gy, gw, gh, _ = rows[g[0]]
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
    labels: np.ndarray, stats: np.ndarray, ks: list[int], h: np.ndarray, params: RegionParams, min_area: int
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
    boxes = stats.tolist()  # plain ints, cheaper than numpy rows; a split changes only its own row
    for k in ks:
        x, y, w, hh, area = boxes[k]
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


def objects(
    free: np.ndarray,
    near: Window,
    ring: np.ndarray | None,
    depth: np.ndarray,
    h: np.ndarray,
    grey: np.ndarray,
    intr: Intrinsics,
    params: RegionParams,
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
    min_area = params.min_area * pixel_scale(h.shape[1]) ** 2
    ks = [k for k in range(1, len(stats)) if k not in arm]
    stats, bases = _split_plates(labels, stats, ks, hw, params, min_area)
    order = [k for k in (np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1).tolist() if k not in arm]
    oy, ox = window[0].start, window[1].start
    rows = stats.tolist()  # plain ints: cheaper than numpy scalars for a few boxes
    objects = []
    for group in _nested_groups(rows, order, labels, hw):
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
        objects.append(region(local, box, area, depth, h, grey, intr, bases.get(group[0], 0.0)))
    objects.sort(key=lambda r: -r.area)
    return objects
