"""Frame order back from replicas: N workers each take the frames with ``seq % N == k`` and return
their results in their own order; ``FrameOrder`` releases them in frame order.

A result is released once every frame before it is accounted for: released, or known never to
come. A worker handles its frames in order, so once worker ``s % N`` has returned a frame after
``s``, frame ``s`` will not come (it was rejected upstream, or the stream began after it) and is
skipped. Nothing waits on a clock. ``wait=False`` (live streams) never holds a result back: it is
released if it is newer than the last one released, and dropped (counted) otherwise.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Generic, TypeVar

T = TypeVar("T")


class FrameOrder(Generic[T]):
    """Results of ``replicas`` workers (``push(seq, item)`` in arrival order) -> frame order."""

    def __init__(self, replicas: int, wait: bool = True) -> None:
        if replicas < 1:
            raise ValueError(f"replicas must be >= 1, got {replicas}")
        self.replicas, self.wait = replicas, wait
        self._held: dict[int, T] = {}
        self._latest = [-1] * replicas
        """The newest seq each worker has returned."""
        self.next_seq = 0
        """The first frame not yet accounted for."""
        self.late = 0
        """Results dropped because a newer one was already released (``wait=False`` only)."""

    def push(self, seq: int, item: T) -> list[T]:
        """Take one worker's result; return what can be released now, in frame order."""
        if seq < self.next_seq:
            self.late += 1
            return []
        if not self.wait:
            self.next_seq = seq + 1
            return [item]
        worker = seq % self.replicas
        self._latest[worker] = max(self._latest[worker], seq)
        self._held[seq] = item
        return list(self._release())

    def _release(self) -> Iterable[T]:
        while self._held:
            seq = self.next_seq
            if seq in self._held:
                yield self._held.pop(seq)
            elif self._latest[seq % self.replicas] < seq:
                return  # its worker may still return it
            self.next_seq = seq + 1

    @property
    def held(self) -> int:
        """Results waiting for an earlier frame."""
        return len(self._held)
