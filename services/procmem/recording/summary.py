"""What a recording holds, at a glance: per-channel counts, bytes, rates and times."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass(slots=True)
class ChannelSummary:
    """What one channel (one Zenoh key) holds."""

    key: str
    encoding: str
    schema: str
    count: int = 0
    bytes: int = 0
    first_ns: int | None = None
    last_ns: int | None = None

    @property
    def rate_hz(self) -> float:
        """Messages per second over the channel's own span (0 for fewer than two messages)."""
        if self.count < 2 or self.first_ns is None or self.last_ns is None or self.last_ns == self.first_ns:
            return 0.0
        return (self.count - 1) / ((self.last_ns - self.first_ns) / 1e9)


@dataclass(slots=True)
class RecordingSummary:
    """A whole file at a glance (what ``procmem info`` prints)."""

    path: Path
    size_bytes: int
    profile: str
    library: str
    truncated: bool
    chunk_count: int
    compression: list[str]
    channels: list[ChannelSummary] = field(default_factory=list)
    schemas: list[str] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        return sum(c.count for c in self.channels)

    @property
    def start_ns(self) -> int | None:
        return min((c.first_ns for c in self.channels if c.first_ns is not None), default=None)

    @property
    def end_ns(self) -> int | None:
        return max((c.last_ns for c in self.channels if c.last_ns is not None), default=None)

    @property
    def duration_ns(self) -> int:
        start, end = self.start_ns, self.end_ns
        return 0 if start is None or end is None else end - start
