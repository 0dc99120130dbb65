"""A PrimeSense-like RGB-D sensor model applied to the ideal render.

Depth: Nguyen et al. (2012) axial noise sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 plus the angle
term (theta clipped at 80 degrees), 1/8-pixel disparity quantisation at VGA, holes at depth
edges, at grazing angles, in the IR projector's shadow and as speckle, and no return outside
0.35-1.4 m. Colour: lighting gain/offset/tint, a slight optical blur and sensor noise.

Noise is mostly fixed-pattern (the projected speckle pattern is static, so a static scene gives
mostly the same depth every frame, as a real Carmine does), with a per-frame flicker on a small
share of pixels. That is also what keeps recordings small: unchanged pixels compress away.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from procmem.core.sim.camera import BASELINE_M, CARMINE_VGA

RANGE_M = (0.35, 1.4)
GRAZING_COS = np.float32(np.cos(np.radians(78.0)))
COS_80 = np.float32(np.cos(np.radians(80.0)))
ANGLE_TERM = (lambda t: (1e-4 * t**2 / (np.pi / 2 - t) ** 2).astype(np.float32))(
    np.arccos(np.clip(np.linspace(0.0, 1.0, 1024), COS_80, 1.0))
)
"""Nguyen's angle term 1e-4 theta^2 / (pi/2 - theta)^2 (theta clipped at 80 deg), tabulated by cos theta"""
FB8 = 8.0 * CARMINE_VGA[2] * BASELINE_M
"""8 x focal length (VGA pixels) x baseline: depth = FB8 / disparity in 1/8 pixels"""
FLICKER = 0.002
"""share of pixels that get fresh noise each frame"""


@dataclass
class Sensor:
    """Per-recording sensor state: noise level, lighting, and the fixed noise patterns."""

    width: int
    height: int
    fx: float
    seed: int
    level: float = 1.0
    colour_level: float = 1.0
    gain: float = 1.0
    offset: float = 0.0
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    _fixed: dict[str, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng([self.seed, 7])
        shape = (self.height, self.width)
        self._fixed = {
            "z": rng.standard_normal(shape, np.float32),
            "u": rng.random(shape, np.float32),
            "rgb": rng.standard_normal((*shape, 3), np.float32),
            "cols": np.arange(self.width, dtype=np.float32)[None, :],
        }

    def depth_mm(self, z: np.ndarray, cos: np.ndarray, frame: int) -> np.ndarray:
        """Depth in millimetres (uint16, 0 = no return) from ideal camera-z ``z`` (inf = nothing)."""
        fix = self._fixed
        valid = np.isfinite(z)
        zt = np.where(valid, z, np.float32(0.0))
        holes = ~valid
        holes |= self._shadow(zt, valid)
        holes |= cos < GRAZING_COS
        noisy = zt
        if self.level > 0:
            sigma = (zt - np.float32(0.4)) ** 2
            sigma *= np.float32(0.0019)
            sigma += np.float32(0.0012)
            angle = ANGLE_TERM[(cos * np.float32(len(ANGLE_TERM) - 1)).astype(np.int16)]
            sigma += angle / np.sqrt(zt + np.float32(0.1))
            eps = fix["z"].copy()
            rng = np.random.default_rng([self.seed, frame])
            flick = rng.integers(0, zt.size, int(FLICKER * zt.size))
            eps.flat[flick] = rng.standard_normal(flick.size, np.float32)
            sigma *= eps
            sigma *= np.float32(self.level)
            noisy = zt + sigma
            holes |= self._edges(zt) & (fix["u"] < np.float32(0.6))
            holes |= fix["u"] > np.float32(1.0 - 0.003 * self.level)
        np.maximum(noisy, np.float32(1e-3), out=noisy)
        disparity = np.rint(np.float32(FB8) / noisy)
        np.maximum(disparity, np.float32(1.0), out=disparity)
        zq = np.float32(FB8 * 1000.0) / disparity
        holes |= (zq < np.float32(RANGE_M[0] * 1000)) | (zq > np.float32(RANGE_M[1] * 1000))
        zq[holes] = 0
        return (zq + np.float32(0.5)).astype(np.uint16)

    def _edges(self, z: np.ndarray) -> np.ndarray:
        """Pixels beside a depth discontinuity (mixed pixels are rejected by the sensor)."""
        thr = np.maximum(np.float32(0.02), z * np.float32(5.0 / CARMINE_VGA[2]))
        jump_x = np.abs(np.diff(z, axis=1)) > thr[:, 1:]
        jump_y = np.abs(np.diff(z, axis=0)) > thr[1:, :]
        out = np.zeros(z.shape, bool)
        out[:, 1:] |= jump_x
        out[:, :-1] |= jump_x
        out[1:, :] |= jump_y
        out[:-1, :] |= jump_y
        return out

    def _shadow(self, z: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """Pixels the projector (BASELINE_M to the right) cannot light: the pattern column
        s = u - f b / z must increase along a row; a pixel whose s exceeds the minimum of s to its
        right is hidden from the projector by something nearer."""
        with np.errstate(divide="ignore"):
            s = np.where(valid, self._fixed["cols"] - self.fx * BASELINE_M / z, np.inf).astype(np.float32)
        suffix = np.minimum.accumulate(s[:, ::-1], axis=1)[:, ::-1]
        right = np.full_like(s, np.inf)
        right[:, :-1] = suffix[:, 1:]
        return valid & (s > right + 0.25)

    def colour_bgr(self, rgb: np.ndarray, frame: int) -> np.ndarray:
        """8-bit BGR image from linear RGB radiance in [0, 1]."""
        scale = (np.asarray(self.tint, np.float32) * np.float32(self.gain * 255.0)).reshape(1, 1, 3)
        img = rgb * scale
        img += np.float32(self.offset * 255.0 + 0.5)
        img = cv2.GaussianBlur(img, (3, 3), 0.6)
        if self.colour_level > 0:
            img += self._fixed["rgb"] * np.float32(1.5 * self.colour_level)
            rng = np.random.default_rng([self.seed, frame, 1])
            flick = rng.integers(0, img.size, int(4 * FLICKER * img.size))
            img.flat[flick] += rng.standard_normal(flick.size, np.float32) * np.float32(
                4.0 * self.colour_level
            )
        np.clip(img, 0, 255, out=img)
        return cv2.cvtColor(img.astype(np.uint8), cv2.COLOR_RGB2BGR)
