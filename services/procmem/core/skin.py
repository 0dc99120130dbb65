"""Skin pixels: the YCrCb box rule (Chai & Ngan) or a colour histogram (Jones & Rehg) trained on
labelled pixels, stored as a 32x32x32 boolean lookup table indexed by (R>>3, G>>3, B>>3).

A fixed rule also fires on reddish objects, so callers keep only the largest skin region
(``largest_blob``) instead of removing every skin pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

YCRCB_LOW = np.array([0, 133, 77], np.uint8)
"""Lower (Y, Cr, Cb) bounds; OpenCV's channel order is Y, Cr, Cb."""
YCRCB_HIGH = np.array([255, 173, 127], np.uint8)
BINS = 32
SQUARE3 = np.ones((3, 3), np.uint8)
"""The 3x3 structuring element of the openings (made once, not per call)."""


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
    training are not skin.
    """

    def __init__(self, *, ratio: float = 1.0) -> None:
        self.ratio = ratio

    def fit(self, bgr: np.ndarray, is_skin: np.ndarray) -> SkinHistogram:
        """``bgr`` (N, 3) uint8 pixels, ``is_skin`` (N,) bool."""
        idx = lut_index(np.asarray(bgr, np.uint8).reshape(-1, 1, 3)).ravel()
        y = np.asarray(is_skin, bool)
        skin = np.bincount(idx[y], minlength=BINS**3).astype(np.float64)
        other = np.bincount(idx[~y], minlength=BINS**3).astype(np.float64)
        p_skin = skin / max(skin.sum(), 1.0)
        p_other = other / max(other.sum(), 1.0)
        self.lut_ = (skin > 0) & (p_skin >= self.ratio * p_other)
        return self

    def predict(self, bgr: np.ndarray) -> np.ndarray:
        """Boolean skin decision per pixel, same leading shape as ``bgr``."""
        return self.lut_[lut_index(bgr)]

    def mask(self, bgr: np.ndarray) -> np.ndarray:
        """uint8 mask (255 = skin) of an HxWx3 image."""
        return self.predict(bgr).astype(np.uint8) * 255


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


def largest_blob(mask: np.ndarray, *, min_area: int, near: tuple[slice, slice] | None = None) -> Blob | None:
    """The largest 8-connected region of a uint8 mask after a 3x3 opening, if big enough.

    ``near``: a window (slices with explicit starts) known to hold every set pixel, so that
    finding them does not scan the whole mask.
    """
    rows, cols = near if near is not None else (slice(0, None), slice(0, None))
    x, y, w, h = cv2.boundingRect(mask[rows, cols])
    if w == 0:
        return None
    # open and label around the set pixels only; the one-pixel margin keeps the opening exact
    rows, cols = even_window(x + cols.start, y + rows.start, w, h, margin=1)
    opened = cv2.morphologyEx(mask[rows, cols], cv2.MORPH_OPEN, SQUARE3)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
    if n <= 1:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    area = int(stats[k, cv2.CC_STAT_AREA])
    if area < min_area:
        return None
    x, y, w, h = (int(v) for v in stats[k, :4])
    full = np.zeros(mask.shape, bool)
    full[rows, cols] = labels == k
    return Blob(mask=full, box=[x + cols.start, y + rows.start, w, h], area=area)
