"""A clock that moves only when code waits on it, so pacing is checked exactly, not against the
wall clock of a loaded machine."""

from __future__ import annotations

import threading

from procmem.runtime import Clock

EPOCH_NS = 1_767_225_600_000_000_000


class FakeClock(Clock):
    """Starts at ``start_ns``; ``wait`` jumps ahead by what was asked, ``advance`` by work done."""

    def __init__(self, start_ns: int = 1_000_000_000) -> None:
        self.now_ns = start_ns
        self.wakes: list[int] = []
        """The time at the end of every wait, in order."""

    def monotonic_ns(self) -> int:
        return self.now_ns

    def time_ns(self) -> int:
        return EPOCH_NS + self.now_ns

    def wait(self, stop: threading.Event, seconds: float) -> bool:
        self.advance(seconds)
        self.wakes.append(self.now_ns)
        return stop.is_set()

    def advance(self, seconds: float) -> None:
        self.now_ns += round(seconds * 1e9)
