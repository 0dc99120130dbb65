"""Voting: per-frame (object, action) labels -> executions, and repeated sequences -> one sequence.

Recognition flickers frame to frame; the memory needs one clean execution per thing the person did
(paper Section III-B: "selecting the most frequently occurred execution"). Two votes live here:

* ``ExecutionVoter``: streaming, frame level. A centred majority over a sliding window of ``window``
  frames smooths the labels, then a run shorter than ``min_frames`` smoothed frames is noise and is
  absorbed by the execution it interrupts. An execution ends when the smoothed label changes (other
  action or object, idle, hand out of view) for at least ``min_frames`` frames, so each is emitted once.
* ``vote_sequences``: sequence level, emart-spec section 3.6, used to consolidate demonstrations.

Pure: no clocks, no I/O. Frames are counted as received, so missing seq numbers do not split anything.
"""

from __future__ import annotations

import collections
from collections.abc import Sequence

Pair = tuple[str, str]
"""An execution label: (object, action)."""
Label = Pair | None
"""A frame's label; None is idle (no action, or the hand acts on nothing or is out of view)."""


def vote_sequences(sequences: Sequence[Sequence[Sequence[str]]]) -> list[Pair]:
    """The position-wise most frequent execution of several sequences of the same task (spec 3.6).

    Length L* = the most common length (ties: the longer). For each position t < L*, the most common
    whole (object, action) pair among the sequences long enough to have one, ties broken by the
    sequence that comes first. Open sub-choices (spec 3.6), not taken: voting per channel instead of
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
