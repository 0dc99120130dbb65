"""Voting: per-frame (object, action) labels -> executions, and repeated sequences -> one sequence.

Recognition flickers frame to frame; the memory needs one clean execution per thing the person did
(paper Section III-B: "selecting the most frequently occurred execution"). Two votes live here:

* ``ExecutionVoter``: streaming, frame level. A centred majority over the frames whose capture
  stamps lie within ``window_s`` seconds around each frame smooths the labels, then a run of
  smoothed labels lasting less than ``min_duration_s`` (first to last stamp) is noise and is
  absorbed by the execution it interrupts. An execution ends when the smoothed label changes
  (other action or object, idle, hand out of view) for at least ``min_duration_s``, so each is
  emitted once. Every duration is in seconds of capture time, so the voter behaves the same at
  any frame rate and through dropped frames. What the hand holds is followed over the emitted
  executions (``HELD_ACTIONS``): a put-down with nothing in the hand is noise, and a move, tilt
  or put-down with something in it acts on that.
* ``vote_sequences``: sequence level (docs/memory.md, "Voting"), used to consolidate demonstrations.

Pure: no clocks, no I/O. Missing frames (seq or stamp gaps) do not split anything.
"""

from __future__ import annotations

import collections
from collections.abc import Sequence
from dataclasses import dataclass, field

Pair = tuple[str, str]
"""An execution label: (object, action)."""
Label = Pair | None
"""A frame's label; None is idle (no action, or the hand acts on nothing or is out of view)."""

DEFAULT_WINDOW_S = 0.5
DEFAULT_MIN_DURATION_S = 0.2
"""Chosen by measurement (docs/voting.md): ``procmem eval executions`` over window x minimum."""
GRASP = "grasp"
PUT_DOWN = "put_down"
HELD_ACTIONS = frozenset({"move", "tilt", PUT_DOWN})
"""Actions on the object in the hand: the one grasped, moved or tilted in this stream and not put
down since. While something is held they act on it, whatever their frames name (a carried object
merges with the arm or with what it passes, and is misnamed). A move or tilt with nothing held
starts a hold (the object travels with the hand: a stream may begin with it in hand); a put-down
with nothing held is noise, absorbed like a run shorter than the minimum (the hand coming down on
an object to grasp it looks like one putting it down)."""
HOLDING = HELD_ACTIONS | {GRASP}
"""The actions that change what the hand holds."""
END_OBJECT_ACTIONS = frozenset({GRASP})
"""Actions whose object is judged on the second half of the execution: what the hand holds at
the end of a grasp, not what it passed on the way."""
SLACK_NS = 1_000_000
"""Stamps within 1 ms of a window's edge count as inside it (stamps of a 30 fps camera are
whole nanoseconds, so 0.2 s is 6 frame periods to within rounding)."""


def vote_sequences(sequences: Sequence[Sequence[Sequence[str]]]) -> list[Pair]:
    """The position-wise most frequent execution of several sequences of the same task.

    Length L* = the most common length (ties: the longer). For each position t < L*, the most common
    whole (object, action) pair among the sequences long enough to have one, ties broken by the
    sequence that comes first. Not taken: voting per channel instead of
    per pair, and aligning sequences of different lengths (e.g. DTW) instead of voting by position.
    """
    if not sequences:
        raise ValueError("vote_sequences needs at least one sequence")
    seqs = [[_pair(e) for e in s] for s in sequences]
    lengths = collections.Counter(len(s) for s in seqs)
    length = max(lengths, key=lambda n: (lengths[n], n))
    voted: list[Pair] = []
    for t in range(length):
        column = [s[t] for s in seqs if len(s) > t]
        counts = collections.Counter(column)
        best = max(counts.values())
        voted.append(next(p for p in column if counts[p] == best))
    return voted


def _pair(e: Sequence[str]) -> Pair:
    if len(e) != 2:
        raise ValueError(f"an execution is an (object, action) pair, got {e!r}")
    return (str(e[0]), str(e[1]))


@dataclass(frozen=True, slots=True)
class Segment:
    """One voted execution: its label, the frames it spans and how many of them voted for it."""

    label: Pair
    first_seq: int
    last_seq: int
    first_stamp_ns: int
    last_stamp_ns: int
    frames: int
    votes: int

    @property
    def vote_share(self) -> float:
        return self.votes / self.frames


@dataclass(slots=True)
class _Run:
    """Frames accumulated under one smoothed action (idle runs are tracked but never emitted)."""

    action: str | None
    first: tuple[int, int] | None = None
    last: tuple[int, int] | None = None
    raw: list[tuple[int, Label]] = field(default_factory=list)
    """(stamp, raw label) of every frame in the run."""

    def add(self, seq: int, stamp_ns: int, raw: Label) -> None:
        if self.first is None:
            self.first = (seq, stamp_ns)
        self.last = (seq, stamp_ns)
        self.raw.append((stamp_ns, raw))

    def segment(self, held: str | None = None) -> Segment | None:
        """The execution: the run's action, on the object most of its frames name (for a grasp,
        most of its second half: the hand closes on what it grasps, and may pass others first);
        a tie goes to the object named last. An action in ``HELD_ACTIONS`` acts on ``held``."""
        if self.action is None or self.first is None or self.last is None:
            return None
        named = [(t, lab[0]) for t, lab in self.raw if lab is not None and lab[1] == self.action]
        if self.action in END_OBJECT_ACTIONS:
            middle = (self.first[1] + self.last[1]) // 2
            named = [n for n in named if n[0] >= middle] or named
        if not named:
            return None
        counts = collections.Counter(obj for _, obj in named)
        best = max(counts.values())
        obj = next(o for _, o in reversed(named) if counts[o] == best)
        if held is not None and self.action in HELD_ACTIONS:
            obj = held
        votes = sum(lab == (obj, self.action) for _, lab in self.raw)
        label = (obj, self.action)
        return Segment(label, self.first[0], self.last[0], self.first[1], self.last[1], len(self.raw), votes)


Frame = tuple[int, int, Label]
"""(seq, stamp_ns, raw label) of one received frame."""


class ExecutionVoter:
    """Streaming frame-level voter: ``push`` each frame's label, get the executions that ended.

    Smoothing is a centred window in time: frame t is labelled by the majority of the received
    frames stamped within ``window_s / 2`` of it, a tie keeping the previous smoothed label (no
    evidence of a change). Being centred, a frame is decided once the frames of its window are in
    (the next frame, expected one frame interval after the latest, would fall outside it), and
    boundaries do not shift. A smoothed run lasting
    less than ``min_duration_s`` is absorbed by the execution in progress, and so is a put-down
    while the hand holds nothing (``HELD_ACTIONS``). ``flush`` ends the stream (a
    demonstration mark): the open execution is emitted and the windows, and what the hand holds,
    start afresh, so no vote spans a mark. Stamps must increase (the service drops and counts
    those that do not).
    """

    def __init__(
        self, *, window_s: float = DEFAULT_WINDOW_S, min_duration_s: float = DEFAULT_MIN_DURATION_S
    ) -> None:
        if not window_s >= 0 or not min_duration_s >= 0:
            raise ValueError("window_s and min_duration_s must be >= 0 seconds")
        self.window_s = window_s
        self.min_duration_s = min_duration_s
        self._half_ns = round(window_s * 5e8)
        self._min_ns = round(min_duration_s * 1e9) - SLACK_NS
        self._reset()

    @property
    def delay_s(self) -> float:
        """How long after an execution's last frame it is emitted, at the least: the window's
        lookahead plus the minimum duration of what follows."""
        return self.window_s / 2 + self.min_duration_s

    def _reset(self) -> None:
        self._recent: collections.deque[Frame] = collections.deque()
        self._next = 0
        """Index in ``_recent`` of the next frame to smooth."""
        self._smoothed: str | None = None
        self._open = _Run(None)
        self._pending: list[Frame] = []
        self._pending_action: str | None = None
        self._held: str | None = None
        """What the hand holds as the open execution starts (``HELD_ACTIONS``), None for nothing."""

    def push(self, seq: int, stamp_ns: int, label: Label) -> list[Segment]:
        """One received frame (stamps increasing; gaps allowed). Returns the executions it ended."""
        # the next frame is expected one interval on: frames whose window ends before it are decided
        step = stamp_ns - self._recent[-1][1] if self._recent else 0
        self._recent.append((seq, stamp_ns, label))
        out: list[Segment] = []
        while (
            self._next < len(self._recent)
            and stamp_ns + step - self._recent[self._next][1] > self._half_ns + SLACK_NS
        ):
            out += self._smooth_next()
        return out

    def flush(self) -> list[Segment]:
        """End of stream: decide the remaining frames, emit the open execution, start afresh."""
        out: list[Segment] = []
        while self._next < len(self._recent):
            out += self._smooth_next()
        self._absorb_pending()
        done = self._open.segment(self._held)
        if done is not None:
            out.append(done)
        self._reset()
        return out

    def _smooth_next(self) -> list[Segment]:
        seq, stamp, raw = self._recent[self._next]
        while stamp - self._recent[0][1] > self._half_ns + SLACK_NS:
            self._recent.popleft()
            self._next -= 1
        counts: collections.Counter[str | None] = collections.Counter()
        for _, t, label in self._recent:
            if t - stamp > self._half_ns + SLACK_NS:
                break
            counts[_action(label)] += 1
        best = max(counts.values())
        tied = [x for x in counts if counts[x] == best]
        smoothed = self._smoothed = tied[0] if len(tied) == 1 else self._smoothed
        self._next += 1
        return self._segment(seq, stamp, raw, smoothed)

    def _segment(self, seq: int, stamp: int, raw: Label, smoothed: str | None) -> list[Segment]:
        if smoothed == self._open.action:
            self._absorb_pending()
            self._open.add(seq, stamp, raw)
            return []
        if not self._pending or smoothed != self._pending_action:
            self._absorb_pending()
            self._pending_action = smoothed
        self._pending.append((seq, stamp, raw))
        if self._pending[-1][1] - self._pending[0][1] < self._min_ns:
            return []
        done = self._open.segment(self._held)
        held = _held_after(done, self._held)
        if held is None and self._pending_action == PUT_DOWN:
            self._absorb_pending()  # nothing in the hand to put down
            return []
        self._held = held
        self._open = _Run(self._pending_action)
        for f in self._pending:
            self._open.add(*f)
        self._pending = []
        return [done] if done is not None else []

    def _absorb_pending(self) -> None:
        for f in self._pending:
            self._open.add(*f)
        self._pending = []


def _held_after(done: Segment | None, held: str | None) -> str | None:
    """What the hand holds after the execution ``done``: the object it grasped, moved or tilted;
    nothing after a put-down."""
    if done is None or done.label[1] not in HOLDING:
        return held
    return None if done.label[1] == PUT_DOWN else done.label[0]


def _action(label: Label) -> str | None:
    return None if label is None else label[1]


Interval = tuple[Pair, int, int]
"""A labelled segment for scoring: (label, first frame seq, last frame seq), inclusive."""


def edit_score(predicted: Sequence[Pair], truth: Sequence[Pair]) -> float:
    """Segmental edit score (Lea et al., CVPR 2017): 1 - Levenshtein / max length, in [0, 1]."""
    if not predicted and not truth:
        return 1.0
    row = list(range(len(truth) + 1))
    for i, p in enumerate(predicted, 1):
        prev, row[0] = row[0], i
        for j, t in enumerate(truth, 1):
            prev, row[j] = row[j], min(row[j] + 1, row[j - 1] + 1, prev + (p != t))
    return 1.0 - row[-1] / max(len(predicted), len(truth))


def f1_counts(
    predicted: Sequence[Interval], truth: Sequence[Interval], overlap: float
) -> tuple[int, int, int]:
    """(tp, fp, fn) of F1@overlap (Lea et al.; as MS-TCN computes it): each predicted segment is a
    true positive if its best-IoU true segment of the same label reaches ``overlap`` and is unmatched."""
    hit = [False] * len(truth)
    tp = fp = 0
    for label, first, last in predicted:
        ious = [
            max(0, min(last, b) - max(first, a) + 1) / (max(last, b) - min(first, a) + 1)
            if lab == label
            else 0.0
            for lab, a, b in truth
        ]
        best = max(range(len(ious)), key=ious.__getitem__, default=None)
        if best is not None and ious[best] >= overlap and not hit[best]:
            tp += 1
            hit[best] = True
        else:
            fp += 1
    return tp, fp, len(truth) - sum(hit)


def f1_score(tp: int, fp: int, fn: int) -> float:
    """F1 from summed counts (1.0 when there is nothing to find and nothing was found)."""
    return 1.0 if tp + fp + fn == 0 else 2 * tp / (2 * tp + fp + fn)
