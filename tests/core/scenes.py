"""Small synthetic RGB-D scenes with known answers, shared by the perception tests."""

from __future__ import annotations

import numpy as np

from procmem.adapters.frames import make_frame
from procmem.core.plane import Intrinsics
from procmem.wire.messages import Frame

QVGA = Intrinsics(fx=285.17, fy=285.17, cx=159.5, cy=119.5)
SKIN_BGR = (120, 150, 210)
"""A skin tone inside the YCrCb box (Cr ~ 170, Cb ~ 100)."""


def plane_depth(
    normal: np.ndarray, d: float, shape: tuple[int, int] = (240, 320), intr: Intrinsics = QVGA
) -> np.ndarray:
    """Depth (metres) of the plane n.X + d = 0 seen through the pinhole camera."""
    h, w = shape
    xn = (np.arange(w) - intr.cx) / intr.fx
    yn = (np.arange(h) - intr.cy) / intr.fy
    denom = normal[0] * xn[None, :] + normal[1] * yn[:, None] + normal[2]
    return (-d / denom).astype(np.float32)


def tilted_normal(degrees: float = 40.0) -> np.ndarray:
    """A table normal pointing up and towards a camera tilted down by ``degrees``."""
    t = np.radians(degrees)
    return np.array([0.0, -np.sin(t), -np.cos(t)])


def table_scene(seed: int = 0, arm: bool = True) -> tuple[np.ndarray, np.ndarray, dict[str, list[int]]]:
    """A grey textured table 0.8 m away, two boxes standing on it and a skin forearm entering from
    the right border whose hand touches one.

    Returns (bgr, depth metres, boxes by name: ``arm`` the whole skin region, ``hand`` its hand
    end, 13 cm from its tip at its depth). Boxes are fronto-parallel slabs 6-8 cm closer than
    the table; the arm floats at the right box's depth.
    """
    rng = np.random.default_rng(seed)
    n = tilted_normal()
    depth = plane_depth(n, 0.8)
    bgr = np.clip(rng.normal(110, 8, (240, 320, 3)), 0, 255).astype(np.uint8)
    boxes = {"left": [60, 100, 40, 50], "right": [180, 90, 50, 60], "arm": [230, 100, 90, 30]}
    if not arm:
        del boxes["arm"]
    for name, (x, y, w, h) in boxes.items():
        z = depth[y + h - 1, x : x + w].mean() - (0.06 if name == "left" else 0.08)
        if name == "arm":
            z = depth[boxes["right"][1] + boxes["right"][3] - 1, 180:230].mean() - 0.08
        depth[y : y + h, x : x + w] = z
        color = SKIN_BGR if name == "arm" else ((40, 160, 40) if name == "left" else (200, 60, 30))
        bgr[y : y + h, x : x + w] = color
        if name != "arm":  # texture, so patches are not flat
            bgr[y : y + h : 6, x : x + w] = 20
    if arm:
        x, y, _, h = boxes["arm"]
        reach = int(0.13 * QVGA.fx / float(depth[y, x]))
        boxes["hand"] = [x, y, reach + 1, h]
    return bgr, depth, boxes


def blocks_scene(
    blocks: list[tuple[float, float, float, float, float, float]], seed: int = 0, noise: float = 0.001
) -> tuple[np.ndarray, np.ndarray, list[list[int]]]:
    """Ray-cast boxes standing on a table 0.8 m from a camera tilted down 40 degrees.

    A block is (x, y, half width, half depth, bottom, top) in metres in table coordinates
    (x right, y away from the camera, z up; origin under the image centre), so its visible side
    faces are rendered as a sensor sees them. Returns (bgr, depth metres with Gaussian noise,
    each block's visible box).
    """
    rng = np.random.default_rng(seed)
    n = tilted_normal()
    up, right = n, np.array([1.0, 0.0, 0.0])  # the camera is on the plane's positive side
    axes = np.stack([right, np.cross(up, right), up], axis=1)  # table axes in camera coordinates
    origin = np.array([0.0, 0.0, 0.8 / np.cos(np.radians(40.0))])  # the optical axis meets the table
    h, w = 240, 320
    xn = (np.arange(w) - QVGA.cx) / QVGA.fx
    yn = (np.arange(h) - QVGA.cy) / QVGA.fy
    rays = np.stack(np.broadcast_arrays(xn[None, :], yn[:, None], np.ones((h, w))), axis=-1)
    o, d = -origin @ axes, rays @ axes  # the camera and its rays (unit depth) in table coordinates
    depth = plane_depth(n, 0.8).astype(np.float64)
    hit = np.full((h, w), -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, (bx, by, hx, hy, z0, z1) in enumerate(blocks):
            lo, hi = np.array([bx - hx, by - hy, z0]), np.array([bx + hx, by + hy, z1])
            t0, t1 = (lo - o) / d, (hi - o) / d
            near = np.minimum(t0, t1).max(axis=-1)
            far = np.maximum(t0, t1).min(axis=-1)
            front = (near <= far) & (near > 0) & (near < depth)
            depth[front], hit[front] = near[front], i
    bgr = np.clip(rng.normal(110, 8, (h, w, 3)), 0, 255).astype(np.uint8)
    boxes = []
    for i in range(len(blocks)):
        ys, xs = np.nonzero(hit == i)
        bgr[ys, xs] = (60 + 80 * i, 200 - 60 * i, 90)
        boxes.append(
            [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]
        )
    depth += rng.normal(0.0, noise, depth.shape)
    return bgr, depth.astype(np.float32), boxes


def qvga_frame(seq: int, bgr: np.ndarray, depth_mm: np.ndarray, stamp_ns: int = 1) -> Frame:
    """A bgr8 Frame with the QVGA intrinsics and depth in millimetres."""
    return make_frame(
        seq=seq,
        stamp_ns=stamp_ns,
        bgr=bgr,
        depth=depth_mm.astype(np.uint16),
        depth_scale=1000.0,
        fx=QVGA.fx,
        fy=QVGA.fy,
        cx=QVGA.cx,
        cy=QVGA.cy,
    )
