"""The pinhole RGB-D camera of the renderer: PrimeSense Carmine intrinsics and a pose above the table.

World frame: the table top is z = 0, x points right, y away from the camera, z up. Camera frame
is OpenCV's (x right, y down, z forward). Rays are stored as (xn, yn, 1) so that a ray parameter
is directly the camera-frame depth z (what an RGB-D sensor reports), never the range.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CARMINE_VGA = (640, 480, 570.3422, 319.5, 239.5)
"""OpenNI defaults for PrimeSense devices at VGA: width, height, f, cx, cy."""
BASELINE_M = 0.075
"""Projector-camera baseline of the Carmine 1.09 (sets disparity and shadow widths)."""


def intrinsics(width: int, height: int) -> tuple[float, float, float]:
    """(f, cx, cy) for a size that divides VGA: halving the size halves f, c' = (c+0.5)/k - 0.5."""
    vw, vh, f, cx, cy = CARMINE_VGA
    if vw * height != vh * width:
        raise ValueError(f"{width}x{height} is not 4:3")
    k = vw / width
    return f / k, (cx + 0.5) / k - 0.5, (cy + 0.5) / k - 0.5


def look_at_rotation(distance: float, pitch_deg: float, yaw_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(R world->camera, camera centre) for a camera ``distance`` from the world origin, looking at it
    ``pitch_deg`` below the horizontal, turned ``yaw_deg`` about the vertical."""
    p, y = np.radians(pitch_deg), np.radians(yaw_deg)
    fwd = np.array([np.sin(y) * np.cos(p), np.cos(y) * np.cos(p), -np.sin(p)])
    right = np.array([np.cos(y), -np.sin(y), 0.0])
    down = np.cross(fwd, right)
    rot = np.stack([right, down, fwd])
    return rot, -distance * fwd


@dataclass
class Camera:
    """Intrinsics, pose and the per-pixel normalised ray grid (computed once)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    rot: np.ndarray
    """world -> camera rotation (rows are the camera axes in world coordinates)"""
    centre: np.ndarray
    """camera centre in world coordinates"""
    xn: np.ndarray = field(init=False, repr=False)
    yn: np.ndarray = field(init=False, repr=False)
    inv_len: np.ndarray = field(init=False, repr=False)
    """1 / |(xn, yn, 1)| per pixel: turns a dot product with the ray into a cosine"""

    def __post_init__(self) -> None:
        self.xn = ((np.arange(self.width) - self.cx) / self.fx).astype(np.float32)
        self.yn = ((np.arange(self.height) - self.cy) / self.fy).astype(np.float32)
        self.inv_len = 1.0 / np.sqrt(self.xn[None, :] ** 2 + self.yn[:, None] ** 2 + 1.0)

    @classmethod
    def carmine(cls, width: int, height: int, distance: float, pitch_deg: float, yaw_deg: float) -> Camera:
        f, cx, cy = intrinsics(width, height)
        rot, centre = look_at_rotation(distance, pitch_deg, yaw_deg)
        return cls(width, height, f, f, cx, cy, rot, centre)

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) in the camera frame."""
        return (points - self.centre) @ self.rot.T

    def project(self, point_cam: np.ndarray) -> tuple[float, float]:
        """Pixel coordinates of one camera-frame point (z > 0)."""
        return (
            float(self.fx * point_cam[0] / point_cam[2] + self.cx),
            float(self.fy * point_cam[1] / point_cam[2] + self.cy),
        )

    def box_rect(self, centre_cam: np.ndarray, axes_cam: np.ndarray) -> tuple[int, int, int, int] | None:
        """Pixel rectangle (x0, y0, x1, y1), exclusive ends, covering the oriented box with centre
        ``centre_cam`` and half-axis vectors as the columns of ``axes_cam``; None when off-screen."""
        corners = centre_cam + _SIGNS @ axes_cam.T
        z = corners[:, 2]
        if z.max() <= 0.05:
            return None
        if z.min() < 0.05:
            return 0, 0, self.width, self.height
        u = self.fx * corners[:, 0] / z + self.cx
        v = self.fy * corners[:, 1] / z + self.cy
        x0, x1 = max(0, int(u.min())), min(self.width, int(u.max()) + 2)
        y0, y1 = max(0, int(v.min())), min(self.height, int(v.max()) + 2)
        if x0 >= x1 or y0 >= y1:
            return None
        return x0, y0, x1, y1


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
