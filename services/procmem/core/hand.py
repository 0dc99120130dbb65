"""The hand: the end of an arm that enters the view and reaches into the table's space.

A skin colour also fires on faces, wood, brown objects and warm light, so the largest skin
region is not necessarily a hand. A hand belongs to an arm, and an arm enters the view: the
surface its skin region lies on (everything above the table that no depth jump cuts off,
sleeve and shaded skin included) touches the image border and either reaches outside the
table's space (a person beside or behind the table) or crosses the border floating above the
table (a forearm held over it, where a can cut by the border stands on it). Its end, the hand,
reaches into the table's space (over the table and below the maximum object height), where it
can act: a face is skin on an entering body too, but stays above and beside the table; a brown
can on the table enters nothing. Of the skin regions that qualify, the largest is the hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from procmem.core.plane import Intrinsics
from procmem.core.skin import SQUARE3, Blob, square

Window = tuple[slice, slice]

BORDER = 3
"""Pixels from the image edge that count as on the border."""
HAND_CANDIDATES = 4
"""Skin regions considered, largest first."""
FLOATING = 0.04
"""Metres above the table: a surface crossing the border higher than this is held, not standing."""
EDGE_BAND = 0.06
"""Share of the image width along each border where missing depth counts as the edge of the view."""
REACH_HEIGHT = 0.05
"""Metres above the table: what lies outside the table's space lower than this (the tabletop's own
edge, a little off its plane) does not make a surface reach outside."""
TIP_MIN_DEPTH = 0.1
"""Metres: the least depth the hand's length is projected at, so a tip without a good depth cannot
make the hand's radius in pixels blow up."""
BEHIND = 0.15
"""Metres: skin this far behind the hand's nearest skin carries the background's depth."""
LUT_SIZE = 256
"""Labels below this map to a mask by ``cv2.LUT`` (a third of numpy's gather)."""
UNDER = 10
"""A surface lies under a skin region when it holds a tenth of its pixels."""
STANDING = 0.02
"""Metres above the table: a surface with points this low over the tabletop stands on it."""
ARM_WIDTH = 0.15
"""Metres: an arm is narrower than this everywhere (a hand, a forearm, an upper arm in a sleeve)."""
MIN_REACH = 0.2
"""Share of the hand end's pixels that must lie in the table's space."""


@dataclass(frozen=True, slots=True)
class Hand:
    """The chosen skin region (hand and visible forearm, all of it cut from the objects) and its
    hand end (what the hand hypothesis describes): box and box-local mask."""

    blob: Blob
    box: list[int]
    mask: np.ndarray


def view_edge(depth: np.ndarray, near: Window) -> np.ndarray:
    """``near``-sized mask of the pixels within ``BORDER`` of the edge of the view: the image's edge
    and, within ``EDGE_BAND`` of it, pixels without depth (registered depth has no return in a
    strip beside one or two borders), computed around the window only."""
    height, width = depth.shape
    band = max(BORDER, round(EDGE_BAND * width))
    rows, cols = near
    y0, y1 = max(rows.start - BORDER, 0), min(rows.stop + BORDER, height)
    x0, x1 = max(cols.start - BORDER, 0), min(cols.stop + BORDER, width)
    ys, xs = np.arange(y0, y1), np.arange(x0, x1)
    in_band = (np.minimum(ys, height - 1 - ys) < band)[:, None] | (np.minimum(xs, width - 1 - xs) < band)[
        None, :
    ]
    out = (in_band & (depth[y0:y1, x0:x1] <= 0)).view(np.uint8)
    if y0 == 0:
        out[0] = 1
    if x0 == 0:
        out[:, 0] = 1
    if y1 == height:
        out[-1] = 1
    if x1 == width:
        out[:, -1] = 1
    if not out.any():
        return np.zeros((rows.stop - rows.start, cols.stop - cols.start), bool)
    grown = cv2.dilate(out, square(2 * BORDER + 1)).view(bool)
    return grown[rows.start - y0 : rows.stop - y0, cols.start - x0 : cols.stop - x0]


class Body:
    """The surfaces above the table in window ``near``: 4-connected regions of the opened mask
    ``surface`` (lifted and on no depth or height cut), labelled on first use. ``space`` marks
    the table's space and ``h`` the heights (window-sized); ``depth`` is the frame's. A surface
    enters the view when it touches the edge of the view and reaches outside the table's space,
    or crosses the edge floating and no wider than an arm."""

    def __init__(
        self,
        surface: np.ndarray,
        space: np.ndarray,
        h: np.ndarray,
        near: Window,
        depth: np.ndarray,
        intr: Intrinsics,
        edge: np.ndarray,
    ) -> None:
        self.surface, self.space, self.h, self.near = surface, space, h, near
        self.depth, self.intr, self.edge = depth, intr, edge
        self._labels: np.ndarray | None = None
        self._anchors: dict[int, tuple[float, float]] = {}

    def crossing(self, blob: Blob) -> tuple[np.ndarray, np.ndarray] | None:
        """The skin region's pixels on the edge of the view (xs, ys, image coordinates), or None."""
        rows, cols = self.near
        bx, by, bw, bh = blob.box  # the blob lies inside the window
        box = slice(by - rows.start, by - rows.start + bh), slice(bx - cols.start, bx - cols.start + bw)
        on = blob.mask[by : by + bh, bx : bx + bw] & self.edge[box]
        if not on.any():
            return None
        ys, xs = np.nonzero(on)
        return xs + bx, ys + by

    def _label(self) -> tuple[np.ndarray, dict[int, tuple[float, float]]]:
        """Labels, and for each entering region the mean image position of the pixels by which it
        enters (on the edge of the view, and outside the table's space)."""
        if self._labels is None:
            opened = cv2.morphologyEx(self.surface.view(np.uint8), cv2.MORPH_OPEN, SQUARE3)
            n, labels = cv2.connectedComponents(opened, connectivity=4)
            self._labels = labels
            edge = self.edge
            border = labels[edge]
            lowest = np.full(n, np.inf, np.float32)
            np.minimum.at(lowest, border, self.h[edge])
            outside = (labels > 0) & ~self.space & (self.h > REACH_HEIGHT)
            out_ids = np.bincount(labels[outside], minlength=n) > 0
            rows, cols = self.near
            for k in np.unique(border[border > 0]).tolist():
                if not out_ids[k] and lowest[k] < FLOATING:
                    continue
                ys, xs = np.nonzero((labels == k) & (edge | outside))
                xs, ys = xs + cols.start, ys + rows.start
                if not out_ids[k] and thickness(labels == k, self.depth[self.near], self.intr) > ARM_WIDTH:
                    continue  # floating where it leaves the view but wider than an arm
                self._anchors[k] = (float(xs.mean()), float(ys.mean()))
        return self._labels, self._anchors

    def anchor(self, blob: Blob) -> tuple[np.ndarray, np.ndarray] | None:
        """Where the skin region's arm enters (one pixel position): the mean of the entering pixels
        of the entering surface it lies on, else of the one it touches most (a depth jump can
        part skin from its sleeve), or None when there is none. Of the surfaces under it, the
        arm's is the nearest: colour and depth of a moving arm are taken a moment apart, so part
        of its skin lies on the depth of what is behind it (the wall)."""
        labels, anchors = self._label()
        if not anchors:
            return None
        local = blob.mask[self.near]
        under = labels[local]
        depth = self.depth[self.near][local]
        near = [
            (float(np.median(depth[under == k])), k)
            for k in np.unique(under).tolist()
            if k in anchors and np.count_nonzero(under == k) * UNDER >= len(under)
        ]
        if near:
            x, y = anchors[min(near)[1]]
            return np.array([x]), np.array([y])
        ring = cv2.dilate(local.view(np.uint8), SQUARE3).view(bool)
        ids, counts = np.unique(labels[ring], return_counts=True)
        best = [(c, k) for k, c in zip(ids.tolist(), counts.tolist(), strict=True) if k in anchors]
        if not best:
            return None
        x, y = anchors[max(best)[1]]
        return np.array([x]), np.array([y])


def hand_end(
    blob: Blob, entry: tuple[np.ndarray, np.ndarray], depth: np.ndarray, intr: Intrinsics, length: float
) -> tuple[list[int], np.ndarray]:
    """Box and box-local mask of the hand end of a skin region entering at pixels ``entry``: the
    tip is the region's pixel farthest from the entry's mean, the hand what lies within
    ``length`` metres of the tip (in the image, at the tip's depth).

    A moving hand's colour and depth are taken a moment apart, so some of its skin pixels carry
    the depth of what is behind it; where they do (more than ``BEHIND`` beyond the nearest
    quarter of the skin around the tip), the hand's depth is that nearest quarter's and those
    pixels are not the hand."""
    bx, by, bw, bh = blob.box
    local = blob.mask[by : by + bh, bx : bx + bw]
    xs, ys = cv2.findNonZero(local.view(np.uint8)).reshape(-1, 2).T + np.array([[bx], [by]], np.int32)
    entry_x, entry_y = (np.add.reduce(v, dtype=np.float64) / len(v) for v in entry)  # their means
    tip = int(np.argmax((xs - entry_x) ** 2 + (ys - entry_y) ** 2))
    zs = depth[ys, xs]
    z = float(zs[tip]) or float(np.median(zs))
    square = (xs - xs[tip]) ** 2 + (ys - ys[tip]) ** 2
    around = zs[(square <= (length * intr.fx / max(z, TIP_MIN_DEPTH)) ** 2) & (zs > 0)]
    nearest = float(np.partition(around, len(around) // 4)[len(around) // 4]) if len(around) else z
    behind = zs > nearest + BEHIND
    if behind.any():
        z = min(z, nearest)
    radius = length * intr.fx / max(z, TIP_MIN_DEPTH)
    keep = (square <= radius * radius) & ~behind
    if not keep.any():
        keep[tip] = True
    xs, ys = xs[keep], ys[keep]
    box = [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]
    out = np.zeros((box[3], box[2]), bool)
    out[ys - box[1], xs - box[0]] = True
    return box, out


def thickness(mask: np.ndarray, depth: np.ndarray, intr: Intrinsics, box: list[int] | None = None) -> float:
    """Metres across the widest part of a region (the diameter of the largest disc inside its
    boolean ``mask``, whose bounding ``box`` is known or found, at the depth there): a limb,
    unlike a box, is narrow everywhere, whatever angle it leaves the view at."""
    x, y, w, h = box if box is not None else cv2.boundingRect(mask.view(np.uint8))
    local = np.zeros((h + 2, w + 2), np.uint8)
    local[1:-1, 1:-1] = mask[y : y + h, x : x + w]
    distance = cv2.distanceTransform(local, cv2.DIST_L2, 3)
    _, radius, _, (cx, cy) = cv2.minMaxLoc(distance)
    z = float(depth[y + cy - 1, x + cx - 1])
    return 2.0 * radius * z / intr.fx


def find_hand(
    blobs: list[Blob], body: Body, depth: np.ndarray, intr: Intrinsics, length: float
) -> Hand | None:
    """The largest of ``blobs`` (skin regions, largest first) that enters the view (crossing the
    border floating, or lying on an entering surface) and whose hand end lies in the table's space."""
    rows, cols = body.near
    for blob in blobs:
        entry = body.crossing(blob)
        if entry is not None and thickness(blob.mask, depth, intr, blob.box) > ARM_WIDTH:
            continue  # wider than an arm: a box cut off by the border
        if entry is None or body.h[entry[1] - rows.start, entry[0] - cols.start].min() < FLOATING:
            anchor = body.anchor(blob)
            if anchor is None:
                continue
            entry = entry if entry is not None else anchor
        box, local = hand_end(blob, entry, depth, intr, length)
        x, y, w, h = box
        space = body.space[y - rows.start : y + h - rows.start, x - cols.start : x + w - cols.start][local]
        if np.count_nonzero(space) >= MIN_REACH * len(space):
            return Hand(blob, box, local)
    return None


def structures(body: Body, ring: np.ndarray | None) -> np.ndarray:
    """Window-sized mask of the surfaces that are not objects on the table: those that reach outside
    the table's space (a person beside it, the wall behind it, a chair) and those that leave the
    view (an arm, a robot's gripper, and an object only partly in view, whose size and look a
    hypothesis would get wrong).
    A surface the hand end touches (``ring``, image-sized) that lies mostly in the table's space
    is kept: an object carried across the table's edge or out of view."""
    outside = body.surface & ~body.space & (body.h > REACH_HEIGHT)
    crossing = body.surface & body.edge
    if not outside.any() and not crossing.any():
        return np.zeros(body.surface.shape, bool)
    opened = cv2.morphologyEx(body.surface.view(np.uint8), cv2.MORPH_OPEN, SQUARE3)
    # what the opening removes has label 0 and drops nothing: on the renders it is all there is
    # (a few noisy pixels at the far table edge), and the labelling is skipped
    outside &= opened.view(bool)
    crossing &= opened.view(bool)
    if not outside.any() and not crossing.any():
        return np.zeros(body.surface.shape, bool)
    n, labels = cv2.connectedComponents(opened, connectivity=4)
    drop = np.zeros(n, bool)
    reaching = np.flatnonzero(np.bincount(labels[outside], minlength=1))  # labels outside, sorted
    if reaching[-1:].any():
        # what stands on the table (its lowest points on the tabletop) is an object even where the
        # visible tabletop ends in front of it (a tall box at the far edge hides the table behind it)
        low = np.bincount(labels[(body.h < STANDING) & body.space], minlength=n)
        drop[reaching] = low[reaching] == 0
    drop[labels[crossing]] = True
    drop[0] = False
    if ring is not None:
        for k in np.flatnonzero(np.bincount(labels[ring[body.near]], minlength=1)).tolist():
            if drop[k]:
                own = labels == k
                drop[k] = 2 * np.count_nonzero(own & body.space) <= np.count_nonzero(own)
    if not drop.any():
        return np.zeros(body.surface.shape, bool)
    if n <= LUT_SIZE:
        table = np.zeros(LUT_SIZE, np.uint8)
        table[:n] = drop
        return cv2.LUT(labels.astype(np.uint8), table).view(bool)
    return drop[labels]
