"""Action features of the hand, per stream, and the object it acts on.

The paper appends the hand's speed (centre displacement between consecutive frames) to the
hand's SIFT descriptor. ``ActionTracker`` keeps the few past frames of one stream needed for
that and for what else measurably helps: the vertical velocity along the table normal, the same
two over a short window, the hand's height, and the acted-on object's distance, height, tilt
(major-axis angle) and its changes, plus the object's recognised class (push_down is done to a
toaster, tilt to a pot or bottle). The tracker forgets its history when seq goes backwards.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from procmem import messages

FEATURE_VERSION = 1
"""Bumped whenever the action or object feature layout changes; models record it."""
WINDOW = 5
"""Frames over which the windowed velocities and changes are taken."""
DEFAULT_DT = 1.0 / 30.0
TOUCH_DISTANCE = 0.15
"""Metres between hand and object centroids within which a non-overlapping object is touched."""
EXTRA = 16
"""Number of hand/object kinematic features after the SIFT descriptor (before the class one-hot)."""


def box_overlap(a: list[int], b: list[int]) -> float:
    """Intersection area of two [x, y, w, h] boxes divided by the area of ``b``."""
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return max(w, 0) * max(h, 0) / max(b[2] * b[3], 1)


def _distance(a: list[float], b: list[float]) -> float:
    return math.dist(a, b)


def select_target(hand: messages.Hypothesis, objects: list[messages.Hypothesis]) -> int | None:
    """The object the hand holds or touches: the most overlapped box, else the nearest within reach."""
    if not objects:
        return None
    overlaps = [box_overlap(hand.box, o.box) for o in objects]
    best = int(np.argmax(overlaps))
    if overlaps[best] > 0:
        return best
    dists = [_distance(hand.centroid, o.centroid) for o in objects]
    near = int(np.argmin(dists))
    return near if dists[near] <= TOUCH_DISTANCE else None


@dataclass(frozen=True, slots=True)
class _Past:
    stamp_ns: int
    hand: np.ndarray
    hand_up: float
    target_top: float
    target_angle: float


def _above(point: list[float], plane: list[float] | None) -> float:
    if plane is None:
        return 0.0
    return float(np.dot(plane[:3], point) + plane[3])


def _angle_change(a: float, b: float) -> float:
    """Absolute difference of two axis angles (degrees, period 180)."""
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


class ActionTracker:
    """Per-stream history; ``features`` gives the kinematic part of one frame's action feature."""

    def __init__(self) -> None:
        self._past: deque[_Past] = deque(maxlen=WINDOW)
        self._last_seq = -1

    def reset(self) -> None:
        self._past.clear()
        self._last_seq = -1

    def features(self, hyps: messages.Hypotheses, target: int | None) -> np.ndarray | None:
        """EXTRA floats for the hand in ``hyps`` (None without a hand); advances the history."""
        if hyps.seq <= self._last_seq:
            self.reset()
        self._last_seq = hyps.seq
        hand = hyps.hand
        if hand is None:
            self._past.clear()
            return None
        c = np.asarray(hand.centroid, np.float64)
        up = _above(hand.centroid, hyps.plane)
        obj = hyps.objects[target] if target is not None else None
        top = obj.height if obj is not None else 0.0
        angle = obj.angle if obj is not None else 0.0
        now = _Past(hyps.stamp_ns, c, up, top, angle)
        prev = self._past[-1] if self._past else now
        first = self._past[0] if self._past else now

        def rate(old: _Past) -> tuple[float, float, float]:
            frames = max(1, len(self._past)) if old is first else 1
            dt = (now.stamp_ns - old.stamp_ns) * 1e-9
            dt = dt if dt > 0 else DEFAULT_DT * frames
            return (
                float(np.linalg.norm(c - old.hand)) / dt,
                (up - old.hand_up) / dt,
                (top - old.target_top) / dt,
            )

        speed1, vup1, _ = rate(prev)
        speed_w, vup_w, vtop_w = rate(first)
        theta = math.radians(2.0 * angle)
        hand_theta = math.radians(2.0 * hand.angle)
        feats = [
            speed1,
            vup1,
            speed_w,
            vup_w,
            up,
            hand.height,
            _distance(hand.centroid, obj.centroid) if obj is not None else TOUCH_DISTANCE * 2,
            top,
            vtop_w,
            math.sin(theta),
            math.cos(theta),
            _angle_change(angle, first.target_angle),
            math.sin(hand_theta),
            math.cos(hand_theta),
            box_overlap(hand.box, obj.box) if obj is not None else 0.0,
            1.0 if obj is not None else 0.0,
        ]
        self._past.append(now)
        return np.asarray(feats, np.float64)
