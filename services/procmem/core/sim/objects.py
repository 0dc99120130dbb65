"""The paper's objects (Fig. 6) as a few textured primitives each, plus the arm and hand.

Object frames have their origin at the centre of the base, z up. Colours are RGB in [0, 1] and
chosen outside the skin-colour range (no reds, oranges, tans or browns) so a skin detector finds
only the hand. Textures are solid (3-D) patterns in the primitive's frame, so they stay glued to
an object when it is carried or tilted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from procmem.core.tasks import OBJECTS


@dataclass(frozen=True)
class Material:
    """A two-colour solid texture: ``solid``, ``checker``, ``stripes`` (along z), ``dots`` or ``rings``."""

    pattern: str
    a: tuple[float, float, float]
    b: tuple[float, float, float] = (0.0, 0.0, 0.0)
    period: float = 0.02
    cap: tuple[float, float, float] | None = None
    """colour of a cylinder's flat ends (the inside of a cup or pot), if different"""

    def albedo(self, px: np.ndarray, py: np.ndarray, pz: np.ndarray, nz_local: np.ndarray) -> np.ndarray:
        """RGB albedo (N, 3) at local hit points."""
        a, b = np.asarray(self.a, np.float32), np.asarray(self.b, np.float32)
        s = 1.0 / self.period
        if self.pattern == "checker":
            sel = (np.floor(px * s) + np.floor(py * s) + np.floor(pz * s)) % 2 == 1
        elif self.pattern == "stripes":
            sel = np.floor(pz * s) % 2 == 1
        elif self.pattern == "dots":
            fx, fy, fz = (px * s) % 1 - 0.5, (py * s) % 1 - 0.5, (pz * s) % 1 - 0.5
            sel = fx * fx + fy * fy + fz * fz < 0.09
        elif self.pattern == "rings":
            sel = np.floor(np.sqrt(px * px + py * py) * s) % 2 == 1
        else:
            sel = np.zeros(px.shape, bool)
        out = np.where(sel[:, None], b, a)
        if self.cap is not None:
            out = np.where((np.abs(nz_local) > 0.5)[:, None], np.asarray(self.cap, np.float32), out)
        return out


@dataclass(frozen=True)
class Part:
    """One primitive of an object: kind, half extents, placement in the object frame, material."""

    kind: str
    size: tuple[float, float, float]
    offset: tuple[float, float, float]
    material: Material
    tilt_y_deg: float = 0.0
    """rotation of the part about the object's y axis (the watering pot's spout)"""


@dataclass(frozen=True)
class ObjectSpec:
    """An object class: its parts, footprint radius and height (for layout and grasping)."""

    name: str
    parts: tuple[Part, ...]
    radius: float
    height: float
    graspable: bool = True


GREEN, DARK = (0.10, 0.52, 0.28), (0.06, 0.08, 0.10)
WHITE, NAVY = (0.92, 0.93, 0.95), (0.10, 0.16, 0.45)

CATALOG: dict[str, ObjectSpec] = {
    s.name: s
    for s in (
        ObjectSpec(
            "watering_pot",
            (
                Part(
                    "cylinder",
                    (0.062, 0.062, 0.065),
                    (0, 0, 0.065),
                    Material("stripes", GREEN, (0.05, 0.32, 0.16), 0.03, DARK),
                ),
                Part(
                    "cylinder",
                    (0.012, 0.012, 0.075),
                    (0.085, 0, 0.085),
                    Material("solid", (0.05, 0.32, 0.16)),
                    50.0,
                ),
                Part("box", (0.05, 0.010, 0.010), (-0.01, 0, 0.14), Material("solid", (0.05, 0.30, 0.15))),
            ),
            0.09,
            0.15,
        ),
        ObjectSpec(
            "flowerpot",
            (
                Part(
                    "cylinder",
                    (0.055, 0.055, 0.045),
                    (0, 0, 0.045),
                    Material("dots", (0.25, 0.30, 0.72), WHITE, 0.025, DARK),
                ),
                Part(
                    "ellipsoid",
                    (0.065, 0.065, 0.055),
                    (0, 0, 0.125),
                    Material("dots", (0.25, 0.62, 0.12), (0.75, 0.15, 0.70), 0.03),
                ),
            ),
            0.065,
            0.18,
            graspable=False,
        ),
        ObjectSpec(
            "bottle",
            (
                Part(
                    "cylinder",
                    (0.034, 0.034, 0.075),
                    (0, 0, 0.075),
                    Material("stripes", (0.05, 0.34, 0.22), (0.80, 0.85, 0.92), 0.05),
                ),
                Part(
                    "cylinder",
                    (0.014, 0.014, 0.035),
                    (0, 0, 0.185),
                    Material("solid", (0.05, 0.34, 0.22), cap=NAVY),
                ),
            ),
            0.04,
            0.22,
        ),
        ObjectSpec(
            "cup",
            (
                Part(
                    "cylinder",
                    (0.042, 0.042, 0.045),
                    (0, 0, 0.045),
                    Material("stripes", WHITE, (0.15, 0.35, 0.80), 0.02, (0.35, 0.38, 0.45)),
                ),
                Part("box", (0.018, 0.007, 0.025), (0.05, 0, 0.05), Material("solid", WHITE)),
            ),
            0.055,
            0.09,
        ),
        ObjectSpec(
            "toy",
            (
                Part(
                    "ellipsoid",
                    (0.045, 0.038, 0.035),
                    (0, 0, 0.035),
                    Material("dots", (0.48, 0.18, 0.68), (0.20, 0.85, 0.85), 0.022),
                ),
                Part(
                    "ellipsoid",
                    (0.026, 0.026, 0.026),
                    (0.012, 0, 0.085),
                    Material("checker", (0.48, 0.18, 0.68), (0.20, 0.85, 0.85), 0.015),
                ),
            ),
            0.05,
            0.11,
        ),
        ObjectSpec(
            "box",
            (
                Part("box", (0.085, 0.065, 0.004), (0, 0, 0.004), Material("solid", (0.10, 0.22, 0.55))),
                Part(
                    "box",
                    (0.085, 0.005, 0.04),
                    (0, 0.06, 0.04),
                    Material("checker", (0.12, 0.30, 0.72), WHITE, 0.02),
                ),
                Part(
                    "box",
                    (0.085, 0.005, 0.04),
                    (0, -0.06, 0.04),
                    Material("checker", (0.12, 0.30, 0.72), WHITE, 0.02),
                ),
                Part(
                    "box",
                    (0.005, 0.065, 0.04),
                    (0.08, 0, 0.04),
                    Material("checker", (0.12, 0.30, 0.72), WHITE, 0.02),
                ),
                Part(
                    "box",
                    (0.005, 0.065, 0.04),
                    (-0.08, 0, 0.04),
                    Material("checker", (0.12, 0.30, 0.72), WHITE, 0.02),
                ),
            ),
            0.11,
            0.08,
        ),
        ObjectSpec(
            "dish",
            (
                Part(
                    "cylinder",
                    (0.10, 0.10, 0.009),
                    (0, 0, 0.009),
                    Material("rings", WHITE, (0.20, 0.45, 0.75), 0.025),
                ),
            ),
            0.10,
            0.018,
        ),
        ObjectSpec(
            "bread",
            (
                Part(
                    "box",
                    (0.050, 0.045, 0.011),
                    (0, 0, 0.011),
                    Material("dots", (0.86, 0.88, 0.76), (0.52, 0.56, 0.40), 0.018),
                ),
            ),
            0.06,
            0.022,
        ),
        ObjectSpec(
            "toaster",
            (
                Part(
                    "box",
                    (0.12, 0.07, 0.085),
                    (0, 0, 0.085),
                    Material("stripes", (0.70, 0.72, 0.76), (0.55, 0.57, 0.62), 0.03),
                ),
                Part("box", (0.09, 0.012, 0.002), (0, 0.025, 0.171), Material("solid", DARK)),
                Part("box", (0.09, 0.012, 0.002), (0, -0.025, 0.171), Material("solid", DARK)),
            ),
            0.13,
            0.17,
            graspable=False,
        ),
    )
}
"""Every object of ``procmem.core.tasks.OBJECTS``, keyed by name."""

LEVER = Part("box", (0.02, 0.012, 0.008), (0.08, -0.082, 0.13), Material("solid", (0.12, 0.12, 0.14)))
"""The toaster's lever, in the toaster frame at its up position; it travels ``LEVER_TRAVEL`` down."""
LEVER_TRAVEL = 0.08

SKIN_TONES = ((0.95, 0.77, 0.66), (0.84, 0.62, 0.48), (0.66, 0.45, 0.33), (0.46, 0.29, 0.21))
"""Light to dark skin albedos; a seed interpolates between neighbours."""
TABLE = Material("checker", (0.62, 0.66, 0.68), (0.58, 0.62, 0.65), 0.05)
FLOOR = (0.30, 0.31, 0.33)

assert tuple(CATALOG) == OBJECTS
