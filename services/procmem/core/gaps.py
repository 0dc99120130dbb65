"""Missing frames in a demonstration: seq gaps whose duration, from the frames' stamps, exceeds a
tolerance. A few dropped frames at camera rate are tolerated (the vote bridges them); a longer hole
means the demonstration did not arrive, and nothing may be learned from it."""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_MAX_GAP_S = 0.25
"""Longest tolerated stretch without frames, seconds (from the stamps on either side of a gap)."""
NS_PER_S = 1e9


@dataclass
class GapTracker:
    """Counts the frames missing in gaps longer than ``max_gap_s`` between observed frames."""

    max_gap_s: float = DEFAULT_MAX_GAP_S
    missing: int = 0
    """Frames missing in gaps beyond the tolerance."""
    longest_s: float = 0.0
    """The longest such gap, seconds."""
    _last: tuple[int, int] | None = None

    def reset(self) -> None:
        self.missing, self.longest_s, self._last = 0, 0.0, None

    def observe(self, seq: int, stamp_ns: int) -> None:
        """Frame ``seq`` arrived (in seq order)."""
        if self._last is not None and seq > self._last[0] + 1:
            span_s = (stamp_ns - self._last[1]) / NS_PER_S
            if span_s > self.max_gap_s:
                self.missing += seq - self._last[0] - 1
                self.longest_s = max(self.longest_s, span_s)
        self._last = (seq, stamp_ns)
