"""Action features of the hand, per stream, and the object it acts on.

The paper appends the hand's speed (centre displacement between consecutive frames) to the
hand's SIFT descriptor. ``ActionTracker`` keeps the past second of one stream and gives the
hand's speed and what else measurably helps: its vertical velocity along the table normal, both
also over a 5-frame window, its height; for the object it acts on: distance and approach rate,
the object's own speed and its speed relative to the hand (near zero while carried), its lift
and height change, its change of tilt (major-axis angle), its box overlap with the hand; and over
the past second, the hand's rise and fall, its peak and lowest speeds and net displacement and
the object's rise and fall (a carry that has come to rest still shows its lift); and the hand's
path while carrying the tracked object (a grasp comes before any carry: the end of a put-down,
the hand slowing over the spot, looked like a grasp's end). The hand's
SIFT is left out: it did not help (docs/perception.md, "Why not the SVMs").

The tracker also follows the acted-on object (``choose_target``) and accumulates its class
scores (``target_label``) while it follows it; a carried object that vanishes keeps its class
for when it reappears. It forgets its history when seq goes backwards.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from procmem.core.hypotheses import Hypotheses, Hypothesis

FEATURE_VERSION = 4
"""Bumped whenever the action or object feature layout or the model's arrays change; models
record it (4: every window in seconds of capture time)."""
STEP_S = 0.1
"""The hand's speed is its displacement since the frame at least this long ago (the previous
frame at 10 frames/s), so its noise does not grow with the frame rate."""
WINDOW_S = 0.5
"""Span (s) of the windowed velocities and changes."""
LONG_S = 1.0
"""Span (s) of the long-window features: a carry's lift, a reach's peak speed, a put-down's
descent stay visible after the hand has come to rest."""
RECENT_S = 0.3
"""Span (s) of the "recent" peak and lowest speeds inside the long window."""
SLACK_S = 0.002
"""Stamps within 2 ms of a span's edge count as on it (camera stamps jitter)."""
AIM_SPEED = 0.05
"""Hand speed (m/s) from which its direction of motion picks the object it reaches for."""
AIM_ALONG = 0.1
"""Weight of an object's distance along the hand's line of motion against its distance from it."""
AIM_MARGIN = 0.02
"""How much better (m) another object must aim than the one the hand was reaching for to take over."""
SLOW_MARGIN = 0.05
"""The same for a hand slower than ``AIM_SPEED`` (a grasp's final approach starts slowly)."""
SUPPORT_PENALTY = 0.05
"""Metres added to the aim score of an object something stands on (``_supports``)."""
SUPPORTED_SHARE = 0.8
"""Share of an object's box inside another's from which it counts as standing on it."""
COVERED_SHARE = 0.5
"""Share of the previous target's box inside the hand's box from which a target that vanished
counts as covered by the hand (kept aside like a lost carried object), not gone."""
CARRIED_SLIP = 0.5
"""An object moves with the hand when its displacement differs from the hand's by less than this
share of the hand's (a static object beside a moving hand differs by all of it)."""
HOLD_DISTANCE = 0.10
"""Hand-object centroid distance (m), plus a quarter of the object's size, within which the
object counts as held or touched (a watering pot's centroid is 12 cm from the hand holding it)."""
HOLD_SIZE = 0.25
RELEASE_DISTANCE = 0.10
"""A carried object (one that has moved with the hand during the hold) stays held up to this much
(m) beyond the holding distance while the hand moves slower than ``RELEASE_SPEED`` (m/s): a
tilted object's centroid swings away from the still hand, or it merges with what it is tilted
over. Without the carry condition a slow grasp approach kept objects it passed."""
RELEASE_SPEED = 0.3
CARRIED_SPEED = 0.1
"""Hand speed (m/s) with the held object followed that makes it carried."""
QVGA_FOCAL = 285.17
"""The sim camera's focal length at 320x240 (PrimeSense Carmine); the unit of ``metric_size``."""
QVGA_WIDTH = 320
"""The image width ``QVGA_FOCAL`` is for."""
SIZE_MIN_DEPTH = 0.05
"""Metres: the least depth ``metric_size`` scales by (a centroid without depth still has a size)."""
NO_TARGET_DISTANCE = 0.5
"""Hand-object distance (m) in the features when there is no target: beyond any held object."""
LOST_S = 3.0
"""Seconds for which a carried object that vanished keeps its class aside for when it
reappears (a lifted bottle joins the arm's region or hides behind the hand for a whole move)."""
FOLLOW_DISTANCE = 0.05
"""How far (m) a held object's centroid may be from where it was, or was carried to, a frame later."""
RELEASE_AFTER_S = 0.3
"""Seconds without a put-down, after one, that end the hold (``ActionTracker.note_action``)."""
PUT_DOWN = "put_down"
HISTORY = 512
"""Most frames kept (the long window at 60 frames/s is 60; this bounds memory on odd stamps)."""

RAW = 16
LONG_FEATURES = 10
EXTRA = RAW + LONG_FEATURES
"""Number of kinematic features (before the class one-hot)."""


def box_overlap(a: list[int], b: list[int]) -> float:
    """Intersection area of two [x, y, w, h] boxes divided by the area of ``b``."""
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return max(w, 0) * max(h, 0) / max(b[2] * b[3], 1)


def aim_scores(hand: Hypothesis, objects: list[Hypothesis], velocity: np.ndarray | None = None) -> np.ndarray:
    """How far (m) each object is from where the hand is heading: for a hand moving faster than
    ``AIM_SPEED``, an object ahead scores its distance from the line of motion plus
    ``AIM_ALONG`` of its distance along it (the hand reaches for what lies on its path, not for
    what it passes); otherwise, and for objects behind the hand, the distance from the hand."""
    at = np.asarray(hand.centroid, np.float64)
    rel = np.array([o.centroid for o in objects], np.float64).reshape(-1, 3) - at
    dist = np.linalg.norm(rel, axis=1)
    speed = float(np.linalg.norm(velocity)) if velocity is not None else 0.0
    if velocity is None or speed < AIM_SPEED:
        return dist + SUPPORT_PENALTY * _supports(objects)
    along = rel @ (velocity / speed)
    perp = np.sqrt(np.maximum(dist**2 - along**2, 0.0))
    return np.where(along > 0, perp + AIM_ALONG * along, dist) + SUPPORT_PENALTY * _supports(objects)


def _supports(objects: list[Hypothesis]) -> np.ndarray:
    """1 for each object another one stands on (a box mostly inside its box, with a higher
    top: bread on its dish), else 0: the hand reaching over a laden plate reaches for what is on it."""
    out = np.zeros(len(objects))
    for i, o in enumerate(objects):
        out[i] = any(
            j != i and p.height > o.height and box_overlap(o.box, p.box) >= SUPPORTED_SHARE
            for j, p in enumerate(objects)
        )
    return out


def select_target(
    hand: Hypothesis, objects: list[Hypothesis], velocity: np.ndarray | None = None
) -> int | None:
    """The object the hand reaches for: the best ``aim_scores`` at its current ``velocity``
    (m/s, camera frame); None without objects."""
    if not objects:
        return None
    return int(np.argmin(aim_scores(hand, objects, velocity)))


def holds(hand: Hypothesis, obj: Hypothesis, width: int, carried: bool, speed: float) -> bool:
    """Whether the hand holds (or touches) ``obj``: its centroid within ``HOLD_DISTANCE`` plus a
    quarter of its size of the hand's, or, for a ``carried`` object while the hand moves slower
    than ``RELEASE_SPEED`` (m/s), ``RELEASE_DISTANCE`` beyond that."""
    dist = float(np.linalg.norm(np.asarray(hand.centroid, np.float64) - np.asarray(obj.centroid)))
    hold = HOLD_DISTANCE + HOLD_SIZE * metric_size(obj, width)
    return dist <= hold or (carried and speed < RELEASE_SPEED and dist <= hold + RELEASE_DISTANCE)


@dataclass(frozen=True, slots=True)
class _Past:
    stamp_ns: int
    hand: np.ndarray
    hand_up: float
    target: np.ndarray | None
    target_top: float
    target_angle: float
    distance: float
    speed: float
    held: bool
    carried: bool
    target_box: list[int] | None = None


def _above(point: list[float] | np.ndarray, plane: list[float] | None) -> float:
    if plane is None:
        return 0.0
    return float(np.dot(plane[:3], point) + plane[3])


def _angle_change(a: float, b: float) -> float:
    """Absolute difference of two axis angles (degrees, period 180)."""
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


def metric_size(h: Hypothesis, image_width: int) -> float:
    """sqrt(pixel area) at the region's depth in metres, with the sim camera's focal length."""
    z = max(h.centroid[2], SIZE_MIN_DEPTH)
    return float(np.sqrt(max(h.area, 1)) * z * (QVGA_WIDTH / max(image_width, 1)) / QVGA_FOCAL)


class ActionTracker:
    """Per-stream history; ``features`` gives the kinematic part of one frame's action feature.

    Every span is seconds of capture time (the frames' stamps): the same motion gives the same
    features at 5 or 60 frames/s and across dropped frames. Stamps must increase within a stream
    (``Recognizer`` drops and counts frames whose stamp does not)."""

    def __init__(self) -> None:
        self._past: deque[_Past] = deque(maxlen=HISTORY)
        self._carried_step = self._standin = False  # set afresh by every choose_target
        self._track: np.ndarray | None = None
        self._lost: np.ndarray | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the stream (seq went backwards: a new recording or a restarted camera)."""
        self._past.clear()
        self.last_seq = -1
        """Seq of the last frame ``features`` took (-1 at a stream's start)."""
        self.last_stamp_ns: int | None = None
        """Stamp of the last frame the history holds (None at a stream's start)."""
        self._continued = self._resumed = self._carried_track = self._release = self._covered = False
        self._put_down_at: int | None = None
        self._track = self._lost = None
        self._lost_stamp = 0
        self._path = self._lost_path = 0.0
        self._path_from: tuple[int, np.ndarray] | None = None

    def _before(self, stamp_ns: int, span_s: float) -> _Past | None:
        """The latest past frame at least ``span_s`` before ``stamp_ns``, else the oldest kept."""
        limit = stamp_ns - round((span_s - SLACK_S) * 1e9)
        for p in reversed(self._past):
            if p.stamp_ns <= limit:
                return p
        return self._past[0] if self._past else None

    def _speed(self, hyps: Hypotheses) -> float:
        """The hand's speed (m/s) since the frame ``STEP_S`` before ``hyps`` (0 without one)."""
        ref = self._before(hyps.stamp_ns, STEP_S)
        if ref is None or hyps.hand is None:
            return 0.0
        return float(np.linalg.norm(np.asarray(hyps.hand.centroid) - ref.hand)) / _span(hyps.stamp_ns, ref)

    def velocity(self, hyps: Hypotheses) -> np.ndarray | None:
        """The hand's velocity over the window up to ``hyps`` (m/s), None without history."""
        hand = hyps.hand
        if hand is None or not self._past or hyps.seq <= self.last_seq:
            return None
        first = self._before(hyps.stamp_ns, WINDOW_S)
        assert first is not None
        return (np.asarray(hand.centroid, np.float64) - first.hand) / _span(hyps.stamp_ns, first)

    def choose_target(self, hyps: Hypotheses) -> int | None:
        """The acted-on object: the one held in the previous frame if one is where the hand
        carried it, else ``select_target`` with the hand's velocity. Held (decided in
        ``features``): within ``HOLD_DISTANCE`` plus a quarter of its size of the hand, or, once
        carried, ``RELEASE_DISTANCE`` beyond that while the hand is slow.

        Holding on to a held object keeps the target through a put-down next to (or a tilt over)
        another object that comes nearer to the hand. Also decides whether the target continues
        the previous frame's (for ``target_label``): while an object is held, whatever the hand
        acts on is it (a carried object merges with what it passes); otherwise an object within
        ``FOLLOW_DISTANCE`` of where the hand's motion carried the previous target (the same
        object, when the hand moves slowly; measured: better than also accepting one that stayed
        put while the hand sped past).

        When the carried object vanishes (no hypothesis where it was carried nor where it was,
        and the nearest is not within holding reach: a lifted bottle joins the arm's region, or
        hides behind the hand; one left where it was is released), its accumulated class is kept
        aside for ``LOST_S`` seconds: the object the hand nears meanwhile stands in for it under
        that class, and the first new target within holding reach resumes its track (and counts
        as carried).
        """
        hand = hyps.hand
        self._continued = self._carried_step = self._resumed = self._standin = False
        if hand is None or not hyps.objects:
            return None
        prev = self._past[-1] if self._past and hyps.seq > self.last_seq else None
        if self._release:  # a put-down has ended: what the hand does next starts afresh
            self._release = self._carried_track = False
            self._lost, prev = None, None
        if prev is None or prev.target is None:
            return select_target(hand, hyps.objects, self.velocity(hyps))
        centres = np.array([o.centroid for o in hyps.objects], np.float64)
        gap = np.linalg.norm(centres - prev.target - (np.asarray(hand.centroid) - prev.hand), axis=1)
        stay = np.linalg.norm(centres - prev.target, axis=1)
        speed = self._speed(hyps)
        carried = prev.carried or self._carried_track
        k = int(np.argmin(gap))
        if prev.held and gap[k] <= FOLLOW_DISTANCE and (carried or self._moves_with(hyps, centres[k])):
            self._continued = True  # the held object, where the hand carried it
            self._carried_step = self._moves_with(hyps, centres[k])
            return k
        velocity = self.velocity(hyps)
        scores = aim_scores(hand, hyps.objects, velocity)
        k = int(np.argmin(scores))
        near = np.minimum(gap, stay)
        same = int(np.argmin(near)) if near.min() <= FOLLOW_DISTANCE else None
        if carried and not prev.held and same is not None and stay[same] <= FOLLOW_DISTANCE:
            carried = self._carried_track = False  # left where it was, the hand away from it: let go
        slow = velocity is None or float(np.linalg.norm(velocity)) < AIM_SPEED
        if same is not None and scores[same] <= scores[k] + (SLOW_MARGIN if slow else AIM_MARGIN):
            k = same  # the object the hand was reaching for, unless it now heads clearly elsewhere
        stayed = float(stay.min()) <= FOLLOW_DISTANCE
        covered = (
            same is None
            and not carried
            and self._lost is None
            and prev.target_box is not None
            and box_overlap(list(hand.box), prev.target_box) >= COVERED_SHARE
        )
        if covered or (carried and not stayed and not holds(hand, hyps.objects[k], hyps.width, True, speed)):
            # the carried object vanished (lifted into the arm's region, hidden by the hand), or
            # the hand now covers what it reached for (bread grasped from above): its class is
            # kept aside for when it reappears; what the hand now nears is another
            self._lost, self._lost_stamp, self._lost_path = self._track, hyps.stamp_ns, self._path
            self._covered = covered
            self._continued = False
        else:
            # a carried object merges with what it nears; a still hand keeps what it holds
            self._continued = k == same or (carried and same is None) or (prev.held and slow)
            self._carried_step = self._continued and self._moves_with(hyps, centres[k])
        since = hyps.stamp_ns - self._lost_stamp
        lost = self._lost is not None and since <= (LOST_S + SLACK_S) * 1e9
        if not self._continued and lost and since > 0 and not (self._covered and k == same):
            self._resumed = self._carried_step = holds(hand, hyps.objects[k], hyps.width, True, speed)
        self._standin = lost and not self._resumed
        return k

    def _moves_with(self, hyps: Hypotheses, centre: np.ndarray) -> bool:
        """Whether the target at ``centre`` moved with the hand over the last ``STEP_S``: the
        hand moved at ``CARRIED_SPEED`` or more and the object by nearly the same displacement."""
        ref = self._before(hyps.stamp_ns, STEP_S)
        if ref is None or ref.target is None or hyps.hand is None:
            return False
        moved = np.asarray(hyps.hand.centroid, np.float64) - ref.hand
        slip = float(np.linalg.norm(centre - ref.target - moved))
        step = float(np.linalg.norm(moved))
        return step >= CARRIED_SPEED * _span(hyps.stamp_ns, ref) and slip <= CARRIED_SLIP * step

    def note_action(self, action: str, stamp_ns: int) -> None:
        """The action recognised in the frame just tracked: once a put-down has given way to
        something else for ``RELEASE_AFTER_S``, the object is let go (its track and a lost
        object's class end), so what the hand does next is judged afresh. Without it, bread put
        into the toaster merged with it, and the push-down that followed was named bread."""
        if action == PUT_DOWN:
            self._put_down_at = stamp_ns
        elif self._put_down_at is not None and stamp_ns - self._put_down_at >= RELEASE_AFTER_S * 1e9:
            self._release, self._put_down_at = True, None

    def target_label(self, scores: np.ndarray) -> int:
        """The class of the target: argmax of its object scores summed over the frames since the
        target stopped continuing the previous frame's (``choose_target``, called before).

        A carried or tilted object seen next to the hand is often misclassified; the frames of
        the approach, where it stands unoccluded on the table, outvote them. A stand-in for a
        lost carried object (``choose_target``) is named after it, its own scores kept apart."""
        s = np.asarray(scores, np.float64)
        if self._resumed and self._lost is not None and len(self._lost) == len(s):
            self._track, self._lost = self._lost + s, None
        elif self._standin and self._lost is not None and len(self._lost) == len(s):
            self._track = self._track + s if self._continued and self._track is not None else s.copy()
            return int(np.argmax(self._lost))
        elif self._continued and self._track is not None and len(self._track) == len(s):
            self._track = self._track + s
        else:
            self._track = s.copy()
        return int(np.argmax(self._track))

    def features(self, hyps: Hypotheses, target: int | None) -> np.ndarray | None:
        """EXTRA floats for the hand in ``hyps`` (None without a hand); advances the history."""
        if hyps.seq <= self.last_seq:
            self.reset()
        self.last_seq = hyps.seq
        self.last_stamp_ns = hyps.stamp_ns
        hand = hyps.hand
        if hand is None:
            self._past.clear()
            self._path_from = None
            return None
        while self._past and hyps.stamp_ns - self._past[0].stamp_ns >= (LONG_S - SLACK_S) * 1e9:
            self._past.popleft()
        c = np.asarray(hand.centroid, np.float64)
        up = _above(c, hyps.plane)
        obj = hyps.objects[target] if target is not None else None
        oc = np.asarray(obj.centroid, np.float64) if obj is not None else None
        top = obj.height if obj is not None else 0.0
        angle = obj.angle if obj is not None else 0.0
        dist = float(np.linalg.norm(c - oc)) if oc is not None else NO_TARGET_DISTANCE
        last = self._past[-1] if self._past else None
        step, first = self._before(hyps.stamp_ns, STEP_S), self._before(hyps.stamp_ns, WINDOW_S)
        speed = self._speed(hyps)
        held = carrying = False
        if not (self._continued or self._resumed or self._standin):
            self._carried_track = False  # a new track
        if obj is not None:
            was = (last is not None and last.carried) or self._resumed or self._carried_track
            held = holds(hand, obj, hyps.width, was, speed)
            carrying = held and (was or self._carried_step)
        if obj is None:
            self._path = 0.0
        elif self._resumed or self._standin:
            self._path = self._lost_path
        elif not self._continued:
            self._path = 0.0
        self._carried_track |= carrying
        self._advance_path(hyps.stamp_ns, c, carrying)
        box = list(obj.box) if obj is not None else None
        now = _Past(hyps.stamp_ns, c, up, oc, top, angle, dist, speed, held, carrying, box)
        step, first = step or now, first or now
        dt1, dtw = _span(hyps.stamp_ns, step), _span(hyps.stamp_ns, first)
        hand_v = (c - first.hand) / dtw
        obj_v = (oc - first.target) / dtw if oc is not None and first.target is not None else np.zeros(3)
        raw = [
            speed,
            (up - step.hand_up) / dt1,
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
            min(self._path, 1.0),  # m, capped: a carry's length beyond 1 m says nothing more
        ]
        self._past.append(now)
        return np.array(raw + self._long(), np.float64)

    def _advance_path(self, stamp_ns: int, hand: np.ndarray, carrying: bool) -> None:
        """Add the hand's displacement to the carried path in steps of at least ``STEP_S``, so
        the centroid's frame-to-frame jitter does not lengthen it at high frame rates."""
        if not carrying or self._path_from is None:
            self._path_from = (stamp_ns, hand)
            return
        since, at = self._path_from
        if stamp_ns - since >= (STEP_S - SLACK_S) * 1e9:
            self._path += float(np.linalg.norm(hand - at))
            self._path_from = (stamp_ns, hand)

    def _long(self) -> list[float]:
        """Over the last ``LONG_S`` seconds (this frame included): the hand's rise since the
        window began, since its lowest and its fall from its highest point; its peak speed over
        the window and over the last ``RECENT_S``, its lowest speed over those, its net
        displacement; the target's rise from its lowest top and fall from its highest; the share
        of the window the history covers."""
        past = list(self._past)
        now = past[-1].stamp_ns
        ups = np.array([p.hand_up for p in past])
        tops = np.array([p.target_top for p in past])
        steps = np.array([p.speed for p in past[1:]] or [0.0])  # speeds within the window
        recent = [p.speed for p in past[1:] if now - p.stamp_ns < (RECENT_S - SLACK_S) * 1e9] or [0.0]
        return [
            float(ups[-1] - ups[0]),
            float(ups[-1] - ups.min()),
            float(ups.max() - ups[-1]),
            float(steps.max()),
            float(max(recent)),
            float(min(recent)),
            float(np.linalg.norm(past[-1].hand - past[0].hand)),
            float(tops[-1] - tops.min()),
            float(tops.max() - tops[-1]),
            min(1.0, (now - past[0].stamp_ns) * 1e-9 / LONG_S + STEP_S),
        ]


def _span(stamp_ns: int, since: _Past) -> float:
    """Seconds from ``since`` to ``stamp_ns`` (a millisecond at least: the same frame gives 0)."""
    return max((stamp_ns - since.stamp_ns) * 1e-9, 1e-3)
