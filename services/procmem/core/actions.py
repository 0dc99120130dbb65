"""Action features of the hand, per stream, and the object it acts on.

The paper appends the hand's speed (centre displacement between consecutive frames) to the
hand's SIFT descriptor. ``ActionTracker`` keeps the few past frames of one stream needed for
that and for what else measurably helps (each was kept because it raised held-out action
accuracy): the vertical velocity along the table normal, both over a short window, the hand's
height, and for the object it acts on: distance and approach rate, the object's own speed and
its speed relative to the hand (near zero while carried), its lift and height change, and its
change of tilt (major-axis angle). Speeds are also given as radial-basis bumps so a linear SVM
can tell "still" from "slow" from "fast", and all pairwise products are appended. The tracker
forgets its history when seq goes backwards.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from procmem import messages

FEATURE_VERSION = 1
"""Bumped whenever the action or object feature layout changes; models record it."""
WINDOW = 5
"""Frames over which the windowed velocities and changes are taken."""
DEFAULT_DT = 1.0 / 30.0
LOOKAHEAD = 0.3
"""Seconds ahead at which the hand's position picks the object it reaches for."""
HOLD_DISTANCE = 0.10
"""Hand-object centroid distance (m) within which the object counts as held or touched."""
FOLLOW_DISTANCE = 0.05
"""How far (m) a held object's centroid may be from where it was, or was carried to, a frame later."""

BUMPS: tuple[tuple[int, np.ndarray], ...] = (
    (2, np.arange(0.0, 0.61, 0.1)),  # windowed hand speed, m/s
    (3, np.arange(-0.4, 0.41, 0.1)),  # windowed vertical velocity, m/s
    (6, np.arange(-0.5, 0.51, 0.1)),  # approach rate to the object, m/s
    (8, np.arange(0.0, 0.51, 0.1)),  # object speed relative to the hand, m/s
    (12, np.arange(0.0, 41.0, 5.0)),  # object tilt change over the window, degrees
    (4, np.arange(0.0, 0.31, 0.05)),  # hand height above the table, m
    (5, np.arange(0.0, 0.41, 0.05)),  # hand-object distance, m
)
"""(index into the raw kinematics, bump centres) expanded into radial-basis features."""
RAW = 15
PAIRS = np.triu_indices(RAW)
"""Products of every pair of raw kinematics (and squares): "fast and carried" is move, "fast and
empty-handed" a reach; with them the linear SVM's held-out accuracy rose from 0.71 to 0.78."""
EXTRA = RAW + sum(len(c) for _, c in BUMPS) + len(PAIRS[0])
"""Number of kinematic features after the SIFT descriptor (before the class one-hot)."""


def box_overlap(a: list[int], b: list[int]) -> float:
    """Intersection area of two [x, y, w, h] boxes divided by the area of ``b``."""
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return max(w, 0) * max(h, 0) / max(b[2] * b[3], 1)


def select_target(
    hand: messages.Hypothesis, objects: list[messages.Hypothesis], velocity: np.ndarray | None = None
) -> int | None:
    """The object the hand holds, touches or reaches for: the nearest one (3-D centroids) to where
    the hand will be in ``LOOKAHEAD`` seconds at its current ``velocity`` (m/s, camera frame)."""
    if not objects:
        return None
    at = np.asarray(hand.centroid, np.float64)
    if velocity is not None:
        at = at + LOOKAHEAD * velocity
    return int(np.argmin([float(np.linalg.norm(at - np.asarray(o.centroid))) for o in objects]))


@dataclass(frozen=True, slots=True)
class _Past:
    stamp_ns: int
    hand: np.ndarray
    hand_up: float
    target: np.ndarray | None
    target_top: float
    target_angle: float
    distance: float


def _above(point: list[float] | np.ndarray, plane: list[float] | None) -> float:
    if plane is None:
        return 0.0
    return float(np.dot(plane[:3], point) + plane[3])


def _angle_change(a: float, b: float) -> float:
    """Absolute difference of two axis angles (degrees, period 180)."""
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


def _bumps(raw: np.ndarray) -> np.ndarray:
    parts = []
    for index, centres in BUMPS:
        width = float(centres[1] - centres[0])
        parts.append(np.exp(-0.5 * ((raw[index] - centres) / width) ** 2))
    return np.concatenate(parts)


class ActionTracker:
    """Per-stream history; ``features`` gives the kinematic part of one frame's action feature."""

    def __init__(self) -> None:
        self._past: deque[_Past] = deque(maxlen=WINDOW)
        self._last_seq = -1

    def reset(self) -> None:
        self._past.clear()
        self._last_seq = -1

    def velocity(self, hyps: messages.Hypotheses) -> np.ndarray | None:
        """The hand's velocity over the window up to ``hyps`` (m/s), None without history."""
        hand = hyps.hand
        if hand is None or not self._past or hyps.seq <= self._last_seq:
            return None
        first = self._past[0]
        span = (hyps.stamp_ns - first.stamp_ns) * 1e-9
        span = span if span > 0 else DEFAULT_DT * len(self._past)
        return (np.asarray(hand.centroid, np.float64) - first.hand) / span

    def choose_target(self, hyps: messages.Hypotheses) -> int | None:
        """The acted-on object: the one held in the previous frame if it is still there (it moved
        with the hand, or stayed put), else ``select_target`` with the hand's velocity.

        Holding on to a held object keeps the target through a put-down next to (or a tilt over)
        another object that comes nearer to the hand.
        """
        hand = hyps.hand
        if hand is None or not hyps.objects:
            return None
        prev = self._past[-1] if self._past and hyps.seq > self._last_seq else None
        if prev is not None and prev.target is not None and prev.distance <= HOLD_DISTANCE:
            moved = np.asarray(hand.centroid) - prev.hand
            centres = np.array([o.centroid for o in hyps.objects], np.float64)
            gap = np.minimum(
                np.linalg.norm(centres - prev.target, axis=1),
                np.linalg.norm(centres - prev.target - moved, axis=1),
            )
            k = int(np.argmin(gap))
            if gap[k] <= FOLLOW_DISTANCE:
                return k
        return select_target(hand, hyps.objects, self.velocity(hyps))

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
        up = _above(c, hyps.plane)
        obj = hyps.objects[target] if target is not None else None
        oc = np.asarray(obj.centroid, np.float64) if obj is not None else None
        top = obj.height if obj is not None else 0.0
        angle = obj.angle if obj is not None else 0.0
        dist = float(np.linalg.norm(c - oc)) if oc is not None else 0.5
        now = _Past(hyps.stamp_ns, c, up, oc, top, angle, dist)
        prev = self._past[-1] if self._past else now
        first = self._past[0] if self._past else now

        def dt(old: _Past, frames: int) -> float:
            span = (now.stamp_ns - old.stamp_ns) * 1e-9
            return span if span > 0 else DEFAULT_DT * max(frames, 1)

        dt1, dtw = dt(prev, 1), dt(first, len(self._past))
        hand_v = (c - first.hand) / dtw
        obj_v = (oc - first.target) / dtw if oc is not None and first.target is not None else np.zeros(3)
        raw = np.array(
            [
                float(np.linalg.norm(c - prev.hand)) / dt1,
                (up - prev.hand_up) / dt1,
                float(np.linalg.norm(hand_v)),
                (up - first.hand_up) / dtw,
                up,
                dist,
                (dist - first.distance) / dtw,
                float(np.linalg.norm(obj_v)),
                float(np.linalg.norm(obj_v - hand_v)),
                top,
                _above(oc, hyps.plane) - top / 2 if oc is not None else 0.0,
                (top - first.target_top) / dtw,
                _angle_change(angle, first.target_angle),
                box_overlap(hand.box, obj.box) if obj is not None else 0.0,
                1.0 if obj is not None else 0.0,
            ]
        )
        self._past.append(now)
        return np.concatenate([raw, _bumps(raw), np.outer(raw, raw)[PAIRS]])
