"""RANSAC planes on sparse 3-D points, and per-pixel height above a plane.

Hypotheses are drawn in batches and scored together as one matrix product; the loop stops by
the PCL/Open3D rule k = log(1-p)/log(1-w^3), w the best inlier ratio so far (or the smallest
ratio a plane must have to matter, if larger). The winner is refit by least squares (smallest
eigenvector of the inlier covariance) and oriented so that the camera lies on its positive side:
heights of things standing on the table are positive.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Intrinsics:
    """Pinhole camera: focal lengths and principal point, pixels."""

    fx: float
    fy: float
    cx: float
    cy: float


@dataclass(frozen=True, slots=True)
class Plane:
    """a*x + b*y + c*z + d = 0 with (a, b, c) unit length and d > 0 (camera above)."""

    normal: np.ndarray
    d: float
    inlier_fraction: float
    iterations: int

    def coefficients(self) -> list[float]:
        return [float(v) for v in (*self.normal, self.d)]


MAX_BATCH = 256
"""Most hypotheses scored at once after the first batch (a 256 x N distance matrix)."""
PRESCORE_POINTS = 128
PRESCORED = 16
MAX_FLOOR = 0.99
"""The stopping rule's smallest useful inlier ratio is capped below 1 (where it has no value)."""


@functools.cache
def rays(height: int, width: int, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Normalised image coordinates (x/z, y/z) of every pixel, float32 HxW each."""
    u = (np.arange(width, dtype=np.float32) - intr.cx) / intr.fx
    v = (np.arange(height, dtype=np.float32) - intr.cy) / intr.fy
    return np.broadcast_to(u[None, :], (height, width)), np.broadcast_to(v[:, None], (height, width))


def sample_grid(depth: np.ndarray, intr: Intrinsics, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """3-D points (N, 3) of the valid pixels on a grid every ``stride`` pixels (from ``stride // 2``),
    in raster order, and the grid's boolean mask of those pixels."""
    xn, yn = rays(depth.shape[0], depth.shape[1], intr)
    s = slice(stride // 2, None, stride)
    z = depth[s, s]
    ok = z > 0
    zs = z[ok]
    return np.stack([xn[s, s][ok] * zs, yn[s, s][ok] * zs, zs], axis=1).astype(np.float64), ok


def sample_points(depth: np.ndarray, intr: Intrinsics, stride: int) -> np.ndarray:
    """3-D points (N, 3) of the valid pixels on a grid every ``stride`` pixels."""
    return sample_grid(depth, intr, stride)[0]


def _refit(points: np.ndarray) -> tuple[np.ndarray, float]:
    centre = np.add.reduce(points, axis=0) / len(points)  # points.mean(axis=0), less overhead
    centred = points - centre
    normal = np.linalg.eigh(centred.T @ centred)[1][:, 0]
    d = -float(normal @ centre)
    if d < 0:
        normal, d = -normal, -d
    return normal, d


def _planes(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and offsets of the planes through point triples (batch, 3, 3), skipping
    degenerate triples; written out component-wise (the same arithmetic as ``np.cross`` and
    ``np.linalg.norm``), which is several times cheaper for small batches."""
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    normals = np.empty_like(e1)
    normals[:, 0] = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    normals[:, 1] = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    normals[:, 2] = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    sq = normals * normals
    norms = np.sqrt(sq[:, 0] + sq[:, 1] + sq[:, 2])
    ok = norms > 1e-9
    if ok.all():
        normals /= norms[:, None]
        first = tri[:, 0]
    else:
        normals, first = normals[ok] / norms[ok, None], tri[ok, 0]
    return normals, -np.einsum("ij,ij->i", normals, first)


@functools.lru_cache(maxsize=4096)
def _first_batch(n: int, seed: int, batch: int) -> np.ndarray:
    """The first batch of point-index triples a generator seeded ``seed`` draws from ``n`` points.

    Creating the generator costs as much as scoring a batch, and on a table one batch is
    nearly always all RANSAC needs, so the first draws are kept per point count (a few KB each).
    """
    tri = np.random.default_rng(seed).integers(0, n, size=(batch, 3))
    tri.flags.writeable = False
    return tri


def _draws(n: int, seed: int, batch: int, sizes: Iterator[int]) -> Iterator[np.ndarray]:
    """Batches of index triples: the cached first one (``batch`` triples), then the same
    generator's next draws, each as many triples as ``sizes`` asks for at that point."""
    yield _first_batch(n, seed, batch)
    rng = np.random.default_rng(seed)
    rng.integers(0, n, size=(batch, 3))  # past the first batch
    for size in sizes:
        yield rng.integers(0, n, size=(size, 3))


def _counts(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray, threshold: float) -> np.ndarray:
    """Inliers of each plane (normals (K, 3), offsets (K,)) among ``points`` (N, 3)."""
    distance = points @ normals.T
    distance += offsets
    return np.count_nonzero(np.abs(distance, out=distance) < threshold, axis=0)


def fit_plane(
    points: np.ndarray,
    *,
    threshold: float = 0.01,
    probability: float = 0.999,
    batch: int = 12,
    max_iterations: int = 1000,
    min_points: int = 30,
    min_inlier_fraction: float = 0.15,
    min_count: int = 0,
    seed: int = 0,
) -> Plane | None:
    """The dominant plane of ``points`` (N, 3), or None when too few points support one.

    ``batch`` 12: with a table's inlier ratio (~0.8) the stopping rule asks for ~11 hypotheses,
    so one batch usually ends the loop; a larger batch only scores hypotheses nobody needs.
    When it does not (a plane of a fifth of the points asks for ~850), the later batches are as
    large as the rule still asks for, up to ``MAX_BATCH``, and are scored preemptively: all on a
    subset of ``PRESCORE_POINTS`` points, the best ``PRESCORED`` of them on every point.
    ``min_count``: planes with fewer inliers do not matter to the caller, so the stopping rule
    need only be sure not to miss one of that size (far fewer draws among few points).
    """
    n = len(points)
    if n < max(min_points, 3):
        return None
    if min_count > n:
        return None
    floor = min(min_count / n, MAX_FLOOR)
    needed = math.log(1 - probability) / math.log(1 - floor**3) if floor > 0 else float(max_iterations)
    best_count, best = 0, None
    iterations = 0

    def sizes() -> Iterator[int]:  # after the first batch: what the stopping rule still asks for
        while True:
            yield min(max(math.ceil(min(needed, max_iterations) - iterations), batch), MAX_BATCH)

    draws = _draws(n, seed, batch, sizes())
    while iterations < min(needed, max_iterations):
        index = next(draws)
        normals, offsets = _planes(points[index])
        iterations += len(index)
        if not len(normals):
            continue
        if len(normals) > PRESCORED:  # a large batch: only its best on a subset are scored fully
            step = max(1, n // PRESCORE_POINTS)
            keep = np.argsort(-_counts(points[::step], normals, offsets, threshold), kind="stable")[
                :PRESCORED
            ]
            normals, offsets = normals[keep], offsets[keep]
        counts = _counts(points, normals, offsets, threshold)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best_count, best = int(counts[k]), (normals[k], float(offsets[k]))
            w = max(best_count / n, floor)
            needed = math.log(1 - probability) / math.log(1 - w**3) if w < 1 else 0.0
    if best is None:
        return None
    normal, d = best
    fitted = None
    for _ in range(2):
        inliers = np.abs(points @ normal + d) < threshold
        if np.count_nonzero(inliers) < 3:
            return None
        if fitted is not None and inliers.tobytes() == fitted.tobytes():
            break  # the same inliers would give the same plane again
        normal, d = _refit(points[inliers])
        fitted = inliers
    fraction = int(np.count_nonzero(np.abs(points @ normal + d) < threshold)) / n
    if fraction < min_inlier_fraction:
        return None
    return Plane(normal=normal, d=d, inlier_fraction=fraction, iterations=iterations)


def heights(depth: np.ndarray, plane: Plane, intr: Intrinsics) -> np.ndarray:
    """Signed distance of every pixel's 3-D point from the plane (metres; 0 where depth is 0)."""
    xn, yn = rays(depth.shape[0], depth.shape[1], intr)
    a, b, c = (np.float32(v) for v in plane.normal)
    # a * x/z + b * y/z + c per pixel, as a sum of a row and a column term
    scale = (a * xn[:1] + c) + b * yn[:, :1]
    out = np.multiply(depth, scale, out=scale)
    out += np.float32(plane.d)
    out[depth <= 0] = 0
    return out
