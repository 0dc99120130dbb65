"""Voting: per-frame (object, action) labels -> executions, and repeated sequences -> one sequence.

Recognition flickers frame to frame; the memory needs one clean execution per thing the person did
(paper Section III-B: "selecting the most frequently occurred execution"). Two votes live here:

* ``ExecutionVoter``: streaming, frame level. A centred majority over a sliding window of ``window``
  frames smooths the labels, then a run shorter than ``min_frames`` smoothed frames is noise and is
  absorbed by the execution it interrupts. An execution ends when the smoothed label changes (other
  action or object, idle, hand out of view) for at least ``min_frames`` frames, so each is emitted once.
* ``vote_sequences``: sequence level (docs/memory.md, "Voting"), used to consolidate demonstrations.

Pure: no clocks, no I/O. Frames are counted as received, so missing seq numbers do not split anything.
"""

from __future__ import annotations

import collections
from collections.abc import Sequence
from dataclasses import dataclass

Pair = tuple[str, str]
"""An execution label: (object, action)."""
Label = Pair | None
"""A frame's label; None is idle (no action, or the hand acts on nothing or is out of view)."""

DEFAULT_WINDOW = 5
DEFAULT_MIN_FRAMES = 3
"""Chosen by measurement (docs/voting.md): ``procmem eval executions`` over window x min-frames."""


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
    """Frames accumulated under one smoothed label (idle runs are tracked but never emitted)."""

    label: Label
    first: tuple[int, int] | None = None
    last: tuple[int, int] | None = None
    frames: int = 0
    votes: int = 0

    def add(self, seq: int, stamp_ns: int, raw: Label) -> None:
        if self.first is None:
            self.first = (seq, stamp_ns)
        self.last = (seq, stamp_ns)
        self.frames += 1
        self.votes += raw == self.label

    def segment(self) -> Segment | None:
        if self.label is None or self.first is None or self.last is None:
            return None
        return Segment(
            self.label, self.first[0], self.last[0], self.first[1], self.last[1], self.frames, self.votes
        )


Frame = tuple[int, int, Label]
"""(seq, stamp_ns, raw label) of one received frame."""


class ExecutionVoter:
    """Streaming frame-level voter: ``push`` each frame's label, get the executions that ended.

    Smoothing is a centred window: frame t is labelled by the majority of the ``window`` received
    frames around it, a tie keeping the previous smoothed label (no evidence of a change). Being
    centred, decisions lag ``(window - 1) // 2`` frames and boundaries do not shift.
    A smoothed run shorter than ``min_frames`` is absorbed by the execution in progress.
    ``flush`` ends the stream (a demonstration mark): the open execution is emitted and the windows
    start afresh, so no vote spans a mark.
    """

    def __init__(self, *, window: int = DEFAULT_WINDOW, min_frames: int = DEFAULT_MIN_FRAMES) -> None:
        if window < 1 or min_frames < 1:
            raise ValueError("window and min_frames must be >= 1")
        self.window = window
        self.min_frames = min_frames
        self._ahead = (window - 1) // 2
        self._behind = window - 1 - self._ahead
        self._reset()

    def _reset(self) -> None:
        self._recent: collections.deque[Frame] = collections.deque()
        self._next = 0
        """Index in ``_recent`` of the next frame to smooth."""
        self._smoothed: Label = None
        self._open = _Run(None)
        self._pending: list[Frame] = []
        self._pending_label: Label = None

    def push(self, seq: int, stamp_ns: int, label: Label) -> list[Segment]:
        """One received frame (in seq order; gaps allowed). Returns the executions it ended."""
        self._recent.append((seq, stamp_ns, label))
        out: list[Segment] = []
        while self._next < len(self._recent) and len(self._recent) - 1 - self._next >= self._ahead:
            out += self._smooth_next()
        return out

    def flush(self) -> list[Segment]:
        """End of stream: decide the remaining frames, emit the open execution, start afresh."""
        out: list[Segment] = []
        while self._next < len(self._recent):
            out += self._smooth_next()
        self._absorb_pending()
        done = self._open.segment()
        if done is not None:
            out.append(done)
        self._reset()
        return out

    def _smooth_next(self) -> list[Segment]:
        i = self._next
        lo, hi = max(0, i - self._behind), min(len(self._recent), i + self._ahead + 1)
        counts = collections.Counter(self._recent[j][2] for j in range(lo, hi))
        best = max(counts.values())
        seq, stamp, raw = self._recent[i]
        tied = [x for x in counts if counts[x] == best]
        smoothed = self._smoothed = tied[0] if len(tied) == 1 else self._smoothed
        self._next += 1
        while self._next > self._behind:
            self._recent.popleft()
            self._next -= 1
        return self._segment(seq, stamp, raw, smoothed)

    def _segment(self, seq: int, stamp: int, raw: Label, smoothed: Label) -> list[Segment]:
        if smoothed == self._open.label:
            self._absorb_pending()
            self._open.add(seq, stamp, raw)
            return []
        if not self._pending or smoothed != self._pending_label:
            self._absorb_pending()
            self._pending_label = smoothed
        self._pending.append((seq, stamp, raw))
        if len(self._pending) < self.min_frames:
            return []
        done = self._open.segment()
        self._open = _Run(self._pending_label)
        for f in self._pending:
            self._open.add(*f)
        self._pending = []
        return [done] if done is not None else []

    def _absorb_pending(self) -> None:
        for f in self._pending:
            self._open.add(*f)
        self._pending = []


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
