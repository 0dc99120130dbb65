"""Depth hole filling with a joint (cross) bilateral filter guided by the grey image.

OpenCV's headless wheel has no joint bilateral filter, so this is a normalised convolution
evaluated only at hole pixels: valid depth passes through unchanged, and a hole takes the
average of its valid neighbours weighted by spatial distance and by grey-level similarity, so
it is filled from the surface it belongs to rather than from across an edge.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from procmem.core.skin import square


@functools.cache
def _kernel(radius: int, sigma_space: float, sigma_color: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dy, dx) int32 and the spatial weight per window offset, and the 256-entry colour weight table."""
    dy, dx = np.mgrid[-radius : radius + 1, -radius : radius + 1].astype(np.int32)
    spatial = np.exp(-(dy**2 + dx**2) / (2.0 * sigma_space**2)).astype(np.float32).ravel()
    color = np.exp(-(np.arange(256, dtype=np.float32) ** 2) / (2.0 * sigma_color**2)).astype(np.float32)
    return np.stack([dy.ravel(), dx.ravel()]), spatial, color


def _color_weights(grey: np.ndarray, centre: np.ndarray, table: np.ndarray) -> np.ndarray:
    """float32 colour weight of each neighbour's grey level ``grey`` (offset, hole) against its
    hole's ``centre`` level, looked up by grey difference in ``table`` (``_kernel``'s third
    array); OpenCV's absdiff and table lookup
    take a fraction of the time of numpy's widening subtraction and fancy indexing."""
    centres = np.empty_like(grey)
    centres[:] = centre
    diff = cv2.absdiff(grey, centres)
    return cv2.LUT(diff, table)


MAX_REMAP = 32766
"""Columns of one ``cv2.remap`` output at most (OpenCV's limit is below ``SHRT_MAX``)."""


def _gather(image: np.ndarray, maps: np.ndarray) -> np.ndarray:
    """The pixels of ``image`` at the (x, y) int16 pairs of ``maps`` (K, N, 2), 0 outside it."""
    parts = [
        cv2.remap(image, maps[:, i : i + MAX_REMAP], None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
        for i in range(0, maps.shape[1], MAX_REMAP)
    ]
    return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)


def fill_holes(
    depth: np.ndarray,
    grey: np.ndarray,
    *,
    radius: int = 2,
    sigma_space: float = 1.5,
    sigma_color: float = 12.0,
) -> np.ndarray:
    """Fill zero pixels of float ``depth`` (HxW) from valid neighbours of similar grey level.

    Returns a new float32 array; holes with no valid neighbour in the window stay 0. Arrays
    are (window offset, hole): long rows keep numpy's per-call overhead small. The neighbours are
    gathered by ``cv2.remap`` (nearest pixel, 0 outside the image), cheaper than numpy's take.
    """
    depth = np.asarray(depth, np.float32)
    out = depth.copy()
    r = radius
    valid = (depth > 0).view(np.uint8)
    # only holes with a valid pixel in their window can be filled: skip large empty areas
    reachable = cv2.dilate(valid, square(2 * r + 1))
    holes = cv2.findNonZero(cv2.compare(reachable, valid, cv2.CMP_GT))  # (N, 1, 2) x, y
    if holes is None:
        return out
    offsets, spatial, color = _kernel(radius, sigma_space, sigma_color)
    # every neighbour's (x, y) as the int16 pair of a remap map, made by one int32 addition of
    # packed pairs; a pair whose x falls left of the image gets the wrong y, which changes
    # nothing: it lies outside the image either way, where depth is 0 and so is its weight
    packed = holes.astype(np.int16).view(np.int32).reshape(1, -1)
    maps = (packed + (offsets[1] + 65536 * offsets[0])[:, None]).view(np.int16).reshape(len(spatial), -1, 2)
    dq, gq = _gather(depth, maps), _gather(np.asarray(grey, np.uint8), maps)
    weight = _color_weights(gq, gq[len(spatial) // 2], color)  # the middle offset is (0, 0)
    weight *= dq > 0
    # the spatial weights as one matrix-vector product per sum (BLAS) over the offsets
    den = spatial @ weight
    num = spatial @ np.multiply(weight, dq, out=dq)
    filled = np.divide(num, den, out=np.zeros_like(num), where=den > 0)
    xs, ys = holes.reshape(-1, 2).T
    out[ys, xs] = filled
    return out


def depth_edges(depth: np.ndarray, *, absolute: float = 0.01, relative: float = 0.02) -> np.ndarray:
    """Boolean mask of the farther pixel of every 4-neighbour pair whose depths jump.

    A jump is larger than ``absolute + relative * z`` metres, z the nearer depth; marking only
    the far side cuts an object from the hand or arm in front of it while leaving the front
    surface whole. Each pixel's reach ``z + absolute + relative * z`` is computed once (infinite
    for no return, which then neither marks nor is marked), so every pair costs one comparison
    per direction.
    """
    z = np.asarray(depth, np.float32)
    reach = z * np.float32(1.0 + relative)
    reach += np.float32(absolute)
    reach[z <= 0] = np.inf
    edges = np.zeros(z.shape, bool)
    for a, b, ra, rb, ea, eb in (
        (z[:-1], z[1:], reach[:-1], reach[1:], edges[:-1], edges[1:]),
        (z[:, :-1], z[:, 1:], reach[:, :-1], reach[:, 1:], edges[:, :-1], edges[:, 1:]),
    ):
        ea |= a > rb  # a is farther
        eb |= b > ra
    return edges


def height_steps(heights: np.ndarray, step: float) -> np.ndarray:
    """Boolean mask of the lower pixel of every 4-neighbour pair whose heights above the table
    differ by more than ``step`` metres: the foot of something standing against something else,
    which a depth jump along the ray misses when seen from above. (Comparing pixels two apart
    also cut sloped faces and split objects.)"""
    h = np.asarray(heights, np.float32)
    raised = h + np.float32(step)  # a pixel is a step's foot when its neighbour is higher than this
    steps = np.zeros(h.shape, bool)
    for a, b, ra, rb, sa, sb in (
        (h[:-1], h[1:], raised[:-1], raised[1:], steps[:-1], steps[1:]),
        (h[:, :-1], h[:, 1:], raised[:, :-1], raised[:, 1:], steps[:, :-1], steps[:, 1:]),
    ):
        sb |= a > rb
        sa |= b > ra
    return steps
