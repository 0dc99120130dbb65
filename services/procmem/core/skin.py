"""Skin pixels: the YCrCb box rule (Chai & Ngan) or a colour histogram (Jones & Rehg) trained on
labelled pixels, stored as a 32x32x32 boolean lookup table indexed by (R>>3, G>>3, B>>3).

A fixed rule also fires on reddish objects, so callers keep only the largest skin region
(``largest_blob``) instead of removing every skin pixel.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

YCRCB_LOW = np.array([0, 133, 77], np.uint8)
"""Lower (Y, Cr, Cb) bounds; OpenCV's channel order is Y, Cr, Cb."""
YCRCB_HIGH = np.array([255, 173, 127], np.uint8)
BINS = 32


@functools.cache
def square(side: int) -> np.ndarray:
    """The ``side`` x ``side`` structuring element of a dilation or opening (made once per size)."""
    return np.ones((side, side), np.uint8)


SQUARE3 = square(3)
"""The 3x3 structuring element of the openings."""


def skin_rule(bgr: np.ndarray) -> np.ndarray:
    """uint8 mask (255 = skin) by the YCrCb box."""
    return cv2.inRange(cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb), YCRCB_LOW, YCRCB_HIGH)


def lut_index(bgr: np.ndarray) -> np.ndarray:
    """Histogram bin of each pixel: (R>>3)*1024 + (G>>3)*32 + (B>>3)."""
    q = (np.asarray(bgr, np.uint8) >> 3).astype(np.intp)
    return (q[..., 2] << 10) | (q[..., 1] << 5) | q[..., 0]


class SkinHistogram:
    """Bayes histogram classifier: skin where P(rgb|skin) >= ``ratio`` * P(rgb|not skin).

    Equal class-conditional weighting (ratio 1) targets balanced accuracy; bins never seen in
    training are not skin. ``within_rule``: only pixels the YCrCb box also calls skin are (the
    histogram learned real skin and the box excludes the renderer's object colours, each where
    the other is loose).
    """

    def __init__(self, *, ratio: float = 1.0, within_rule: bool = False) -> None:
        self.ratio = ratio
        self.within_rule = within_rule

    def fit(
        self, bgr: np.ndarray, is_skin: np.ndarray, sample_weight: np.ndarray | None = None
    ) -> SkinHistogram:
        """``bgr`` (N, 3) uint8 pixels, ``is_skin`` (N,) bool; ``sample_weight`` (N,) weighs each
        pixel in its class's histogram (equal by default)."""
        idx = lut_index(np.asarray(bgr, np.uint8).reshape(-1, 1, 3)).ravel()
        y = np.asarray(is_skin, bool)
        w = np.ones(len(y)) if sample_weight is None else np.asarray(sample_weight, np.float64)
        skin = np.bincount(idx[y], weights=w[y], minlength=BINS**3)
        other = np.bincount(idx[~y], weights=w[~y], minlength=BINS**3)
        p_skin = skin / max(skin.sum(), 1e-12)
        p_other = other / max(other.sum(), 1e-12)
        self.lut_ = (skin > 0) & (p_skin >= self.ratio * p_other)
        return self

    def predict(self, bgr: np.ndarray) -> np.ndarray:
        """Boolean skin decision per pixel, same leading shape as ``bgr``."""
        found = self.lut_[lut_index(bgr)]
        if self.within_rule:
            shape = found.shape
            found &= skin_rule(np.asarray(bgr, np.uint8).reshape(-1, 1, 3)).reshape(shape) > 0
        return found

    def mask(self, bgr: np.ndarray) -> np.ndarray:
        """uint8 mask (255 = skin) of an HxWx3 image."""
        found = self.lut_[lut_index(bgr)].astype(np.uint8) * 255
        return cv2.bitwise_and(found, skin_rule(bgr)) if self.within_rule else found


def rule_predict(bgr: np.ndarray) -> np.ndarray:
    """The YCrCb rule on (N, 3) pixels, as booleans (for measuring it against labels)."""
    return skin_rule(np.asarray(bgr, np.uint8).reshape(-1, 1, 3)).ravel() > 0


@dataclass(frozen=True, slots=True)
class Blob:
    """One connected region: its mask (HxW bool), box [x, y, w, h] and pixel area."""

    mask: np.ndarray
    box: list[int]
    area: int


def even_window(x: int, y: int, w: int, h: int, margin: int = 0) -> tuple[slice, slice]:
    """Rows and columns of box [x, y, w, h] grown by ``margin`` pixels (not past the image's
    top-left corner; slicing stops at the other edges), then up and left to an even origin.

    OpenCV labels 8-connected regions in 2x2 blocks, so a window whose origin is even numbers
    its regions in the same order as the whole image does (and is several times faster to
    label than the whole image when the mask is sparse).
    """
    x0, y0 = max(x - margin, 0), max(y - margin, 0)
    return slice(y0 & ~1, y + h + margin), slice(x0 & ~1, x + w + margin)


def skin_blobs(
    mask: np.ndarray, *, min_area: int, near: tuple[slice, slice] | None = None, limit: int = 1
) -> list[Blob]:
    """The ``limit`` largest 8-connected regions of a uint8 mask after a 3x3 opening that have
    ``min_area`` pixels, largest first (ties by label order).

    ``near``: a window (slices with explicit starts) known to hold every set pixel, so that
    finding them does not scan the whole mask.
    """
    rows, cols = near if near is not None else (slice(0, None), slice(0, None))
    x, y, w, h = cv2.boundingRect(mask[rows, cols])
    if w == 0:
        return []
    # open and label around the set pixels only; the one-pixel margin keeps the opening exact
    rows, cols = even_window(x + cols.start, y + rows.start, w, h, margin=1)
    opened = cv2.morphologyEx(mask[rows, cols], cv2.MORPH_OPEN, SQUARE3)
    # the labels of connectedComponentsWithStats, whose statistics pass costs more than the
    # labelling; areas by counting labels, boxes only for the regions kept
    n, labels = cv2.connectedComponents(opened, connectivity=8)
    areas = np.bincount(labels.ravel(), minlength=n)[1:]
    blobs = []
    for k in 1 + np.argsort(-areas, kind="stable")[:limit]:
        area = int(areas[k - 1])
        if area < min_area:
            break
        own = labels == k
        bx, by, bw, bh = cv2.boundingRect(own.view(np.uint8))
        full = np.zeros(mask.shape, bool)
        full[rows, cols] = own
        blobs.append(Blob(mask=full, box=[bx + cols.start, by + rows.start, bw, bh], area=area))
    return blobs


def largest_blob(mask: np.ndarray, *, min_area: int, near: tuple[slice, slice] | None = None) -> Blob | None:
    """The largest 8-connected region of a uint8 mask after a 3x3 opening, if big enough."""
    blobs = skin_blobs(mask, min_area=min_area, near=near)
    return blobs[0] if blobs else None
