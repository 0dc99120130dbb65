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
GRAZING_COS = float(np.cos(np.radians(78.0)))
FLICKER = 0.005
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
        zt = np.where(valid, z, 0.0).astype(np.float32)
        holes = ~valid | self._shadow(zt, valid)
        holes |= cos < GRAZING_COS
        noisy = zt
        if self.level > 0:
            theta = np.arccos(np.clip(cos, np.cos(np.radians(80.0)), 1.0))
            sigma = 0.0012 + 0.0019 * (zt - 0.4) ** 2
            sigma += 0.0001 / np.sqrt(np.maximum(zt, 0.1)) * theta**2 / (np.pi / 2 - theta) ** 2
            eps = fix["z"].copy()
            rng = np.random.default_rng([self.seed, frame])
            flick = rng.integers(0, zt.size, int(FLICKER * zt.size))
            eps.flat[flick] = rng.standard_normal(flick.size, np.float32)
            noisy = zt + self.level * sigma * eps
            holes |= self._edges(zt) & (fix["u"] < 0.6)
            holes |= fix["u"] > 1.0 - 0.003 * self.level
        fb8 = 8.0 * CARMINE_VGA[2] * BASELINE_M
        with np.errstate(divide="ignore", invalid="ignore"):
            disparity = np.maximum(np.rint(fb8 / np.maximum(noisy, 1e-3)), 1.0)
        zq = fb8 / disparity
        holes |= (zq < RANGE_M[0]) | (zq > RANGE_M[1])
        return np.where(holes, 0, np.rint(zq * 1000.0)).astype(np.uint16)

    def _edges(self, z: np.ndarray) -> np.ndarray:
        """Pixels beside a depth discontinuity (mixed pixels are rejected by the sensor)."""
        thr = np.maximum(0.02, 5.0 * z / CARMINE_VGA[2])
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
        scale = np.asarray(self.tint, np.float32) * np.float32(self.gain * 255.0)
        img = rgb[..., ::-1] * scale[::-1] + np.float32(self.offset * 255.0)
        img = cv2.GaussianBlur(img, (3, 3), 0.6)
        if self.colour_level > 0:
            img += self._fixed["rgb"] * np.float32(1.5 * self.colour_level)
            rng = np.random.default_rng([self.seed, frame, 1])
            flick = rng.integers(0, img.size, int(4 * FLICKER * img.size))
            img.flat[flick] += rng.standard_normal(flick.size, np.float32) * np.float32(
                4.0 * self.colour_level
            )
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)
