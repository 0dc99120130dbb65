"""The demonstrator's bare arm and hand: skin-coloured ellipsoids (palm, fingers, thumb, forearm,
upper arm), posed from the palm centre, the hand's orientation and how far the fingers are closed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from procmem.core.sim.objects import Material
from procmem.core.sim.render import ARM, Instance

UP = np.array([0.0, 0.0, 1.0])


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation matrix."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def frame_from(axis: np.ndarray, up: np.ndarray = UP) -> np.ndarray:
    """Rotation whose first column is ``axis`` and third is as close to ``up`` as possible."""
    e1 = axis / np.linalg.norm(axis)
    e3 = up - (up @ e1) * e1
    if np.linalg.norm(e3) < 1e-6:
        e3 = np.array([1.0, 0.0, 0.0]) - e1[0] * e1
    e3 /= np.linalg.norm(e3)
    return np.stack([e1, np.cross(e3, e1), e3], axis=1)


def hand_rotation(approach: np.ndarray) -> np.ndarray:
    """Hand frame (fingers along column 0, back of the hand along column 2) reaching along ``approach``."""
    a = np.array([approach[0], approach[1], 0.0])
    a /= np.linalg.norm(a)
    return frame_from(a + np.array([0.0, 0.0, -0.35]))


@dataclass(frozen=True)
class Arm:
    """One demonstrator: hand scale, skin colour, and where the shoulder is."""

    scale: float
    skin: tuple[float, float, float]
    shoulder: np.ndarray

    def instances(self, pos: np.ndarray, rot: np.ndarray, closure: float) -> list[Instance]:
        """Primitives of the arm with the palm centre at ``pos`` and hand frame ``rot``."""
        s, c = self.scale, float(np.clip(closure, 0.0, 1.0))
        skin = Material("solid", self.skin)
        e1, e2, e3 = rot[:, 0], rot[:, 1], rot[:, 2]
        curl = rot @ rotation_about(np.array([0.0, 1.0, 0.0]), np.radians(55.0 * c))
        finger_len = 0.042 * (1 - 0.4 * c) * s
        fingers = pos + e1 * (0.044 * s + finger_len * 0.8) - e3 * 0.025 * c * s
        thumb_rot = rot @ rotation_about(np.array([0.0, 0.0, 1.0]), np.radians(-35.0 + 30.0 * c))
        wrist = pos - e1 * 0.045 * s
        to_shoulder = self.shoulder - wrist
        forearm_dir = to_shoulder / np.linalg.norm(to_shoulder)
        elbow = wrist + forearm_dir * 0.27 * s
        upper = self.shoulder - elbow
        return [
            Instance(ARM, "ellipsoid", np.array([0.05, 0.043, 0.019]) * s, rot, pos, skin),
            Instance(ARM, "ellipsoid", np.array([finger_len, 0.038 * s, 0.013 * s]), curl, fingers, skin),
            Instance(
                ARM,
                "ellipsoid",
                np.array([0.028, 0.011, 0.011]) * s,
                thumb_rot,
                pos + (e2 * 0.038 + e1 * 0.022 - e3 * 0.012) * s,
                skin,
            ),
            Instance(
                ARM,
                "ellipsoid",
                np.array([0.15, 0.034, 0.03]) * s,
                frame_from(-forearm_dir, e3),
                wrist + forearm_dir * 0.125 * s,
                skin,
            ),
            Instance(
                ARM,
                "ellipsoid",
                np.array([0.5 * np.linalg.norm(upper) + 0.03, 0.042 * s, 0.04 * s]),
                frame_from(upper),
                (elbow + self.shoulder) / 2,
                skin,
            ),
        ]
