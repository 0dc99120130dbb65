"""RANSAC table-plane fit on sparse 3-D points, and per-pixel height above that plane.

Hypotheses are drawn in batches and scored together as one matrix product; the loop stops by
the PCL/Open3D rule k = log(1-p)/log(1-w^3), w the best inlier ratio so far. The winner is refit
by least squares (smallest eigenvector of the inlier covariance) and oriented so that the camera
lies on its positive side: heights of things standing on the table are positive.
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


@functools.cache
def rays(height: int, width: int, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Normalised image coordinates (x/z, y/z) of every pixel, float32 HxW each."""
    u = (np.arange(width, dtype=np.float32) - intr.cx) / intr.fx
    v = (np.arange(height, dtype=np.float32) - intr.cy) / intr.fy
    return np.broadcast_to(u[None, :], (height, width)), np.broadcast_to(v[:, None], (height, width))


def sample_points(depth: np.ndarray, intr: Intrinsics, stride: int) -> np.ndarray:
    """3-D points (N, 3) of the valid pixels on a grid every ``stride`` pixels."""
    xn, yn = rays(depth.shape[0], depth.shape[1], intr)
    s = slice(stride // 2, None, stride)
    z = depth[s, s]
    ok = z > 0
    zs = z[ok]
    return np.stack([xn[s, s][ok] * zs, yn[s, s][ok] * zs, zs], axis=1).astype(np.float64)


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


def _draws(n: int, seed: int, batch: int) -> Iterator[np.ndarray]:
    """Batches of index triples: the cached first one, then the same generator's next draws."""
    yield _first_batch(n, seed, batch)
    rng = np.random.default_rng(seed)
    rng.integers(0, n, size=(batch, 3))  # past the first batch
    while True:
        yield rng.integers(0, n, size=(batch, 3))


def fit_plane(
    points: np.ndarray,
    *,
    threshold: float = 0.01,
    probability: float = 0.999,
    batch: int = 12,
    max_iterations: int = 1000,
    min_points: int = 30,
    min_inlier_fraction: float = 0.15,
    seed: int = 0,
) -> Plane | None:
    """The dominant plane of ``points`` (N, 3), or None when too few points support one.

    ``batch`` 12: with a table's inlier ratio (~0.8) the stopping rule asks for ~11 hypotheses,
    so one batch usually ends the loop; a larger batch only scores hypotheses nobody needs.
    """
    n = len(points)
    if n < max(min_points, 3):
        return None
    draws = _draws(n, seed, batch)
    best_count, best = 0, None
    iterations, needed = 0, float(max_iterations)
    while iterations < min(needed, max_iterations):
        tri = points[next(draws)]
        normals, offsets = _planes(tri)
        iterations += batch
        if not len(normals):
            continue
        distance = points @ normals.T
        distance += offsets
        counts = np.count_nonzero(np.abs(distance, out=distance) < threshold, axis=0)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best_count, best = int(counts[k]), (normals[k], float(offsets[k]))
            w = best_count / n
            needed = math.log(1 - probability) / math.log(1 - w**3) if w < 1 else 0.0
    if best is None:
        return None
    normal, d = best
    fitted = None
    for _ in range(2):
        inliers = np.abs(points @ normal + d) < threshold
        if np.count_nonzero(inliers) < 3:
            return None
        if fitted is not None and np.array_equal(inliers, fitted):
            break  # the same inliers would give the same plane again
        normal, d = _refit(points[inliers])
        fitted = inliers
    fraction = float((np.abs(points @ normal + d) < threshold).mean())
    if fraction < min_inlier_fraction:
        return None
    return Plane(normal=normal, d=d, inlier_fraction=fraction, iterations=iterations)


def heights(depth: np.ndarray, plane: Plane, intr: Intrinsics) -> np.ndarray:
    """Signed distance of every pixel's 3-D point from the plane (metres; 0 where depth is 0)."""
    xn, yn = rays(depth.shape[0], depth.shape[1], intr)
    a, b, c = (np.float32(v) for v in plane.normal)
    # a * x/z + b * y/z + c per pixel, as a sum of a row and a column term
    scale = (a * xn[:1] + c) + b * yn[:, :1]
    return depth * scale + np.float32(plane.d) * (depth > 0).view(np.uint8)
