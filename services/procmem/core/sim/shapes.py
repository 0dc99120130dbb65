"""Analytic ray casting of the renderer's primitives (box, cylinder, ellipsoid) in their own frame.

Every function takes the ray origin ``o`` (3 floats, in the primitive's frame) and the ray
directions ``dx, dy, dz`` (arrays of one shape, in that frame, scaled so that the parameter is
camera depth) and returns ``(t, nx, ny, nz)``: the nearest positive hit (``inf`` where the ray
misses) and the outward normal there, in the primitive's frame. Everything is elementwise numpy,
so a primitive costs only the pixels of its screen rectangle.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np

Kind = Literal["box", "cylinder", "ellipsoid"]
Hit = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
INF = np.float32(np.inf)


def _quiet(fn: Callable[..., Hit]) -> Callable[..., Hit]:
    """Rays that miss give inf * 0 = nan in unused normals: keep numpy quiet about it."""

    def wrapped(*args: Any) -> Hit:
        with np.errstate(invalid="ignore", divide="ignore"):
            return fn(*args)

    wrapped.__doc__ = fn.__doc__
    return wrapped


def _front_root(a: np.ndarray, b: np.ndarray, c: np.ndarray | float) -> np.ndarray:
    """Smaller positive root of a t^2 + 2 b t + c = 0 (inf when none or when the origin is inside)."""
    disc = b * b - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(disc)) / a
    return np.where((disc >= 0) & (t > 0), t, INF)


@_quiet
def ellipsoid(size: np.ndarray, o: np.ndarray, dx: np.ndarray, dy: np.ndarray, dz: np.ndarray) -> Hit:
    """Ellipsoid with semi-axes ``size`` centred at the origin."""
    ia, ib, ic = 1.0 / size
    ox, oy, oz = o[0] * ia, o[1] * ib, o[2] * ic
    ex, ey, ez = dx * ia, dy * ib, dz * ic
    t = _front_root(
        ex * ex + ey * ey + ez * ez, ox * ex + oy * ey + oz * ez, ox * ox + oy * oy + oz * oz - 1.0
    )
    return t, (o[0] + t * dx) * ia * ia, (o[1] + t * dy) * ib * ib, (o[2] + t * dz) * ic * ic


@_quiet
def box(size: np.ndarray, o: np.ndarray, dx: np.ndarray, dy: np.ndarray, dz: np.ndarray) -> Hit:
    """Axis-aligned box with half extents ``size`` centred at the origin (slab method)."""
    near = []
    far = None
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, d in enumerate((dx, dy, dz)):
            inv = 1.0 / d
            t1 = (-size[axis] - o[axis]) * inv
            t2 = (size[axis] - o[axis]) * inv
            near.append(np.minimum(t1, t2))
            hi = np.maximum(t1, t2)
            far = hi if far is None else np.minimum(far, hi)
    tnear = np.maximum(np.maximum(near[0], near[1]), near[2])
    assert far is not None
    t = np.where((tnear <= far) & (tnear > 0), tnear, INF)
    normals = [np.where(near[axis] == tnear, -np.sign(d), 0.0) for axis, d in enumerate((dx, dy, dz))]
    return t, normals[0], normals[1], normals[2]


@_quiet
def cylinder(size: np.ndarray, o: np.ndarray, dx: np.ndarray, dy: np.ndarray, dz: np.ndarray) -> Hit:
    """Closed cylinder along z: ``size`` = (radius, radius, half height), centred at the origin."""
    r, hh = float(size[0]), float(size[2])
    t_side = _front_root(dx * dx + dy * dy, o[0] * dx + o[1] * dy, float(o[0] ** 2 + o[1] ** 2 - r * r))
    z_side = o[2] + t_side * dz
    t_side = np.where(np.abs(z_side) <= hh, t_side, INF)
    with np.errstate(divide="ignore", invalid="ignore"):
        cap_z = np.where(dz < 0, hh, -hh)
        t_cap = (cap_z - o[2]) / dz
    cx, cy = o[0] + t_cap * dx, o[1] + t_cap * dy
    t_cap = np.where((t_cap > 0) & (cx * cx + cy * cy <= r * r), t_cap, INF)
    side = t_side <= t_cap
    t = np.minimum(t_side, t_cap)
    nx = np.where(side, (o[0] + t * dx) / r, 0.0)
    ny = np.where(side, (o[1] + t * dy) / r, 0.0)
    nz = np.where(side, 0.0, np.sign(cap_z))
    return t, nx, ny, nz


INTERSECT: dict[str, Callable[..., Hit]] = {"box": box, "cylinder": cylinder, "ellipsoid": ellipsoid}
