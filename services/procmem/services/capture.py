"""``procmem run capture``: the first process, a camera on the bus (frames and demonstration marks).

Examples::

    procmem run capture --source sim:water-flower:1 --fps 30
    procmem run capture --source mcap:recordings/train/water-flower-1.mcap
    procmem run capture --source tum:tests/fixtures/tum --fps 5
    procmem run capture --source realsense --qos deterministic
    procmem run capture --source mcap:recordings/cue/pour-bottle-cue2.mcap --loop   # endless camera

A reader thread keeps the next few items ready (``prefetched``), so opening a looped recording
again or decompressing a chunk never delays a due frame. Capture paces by the monotonic clock
against absolute deadlines (item k is due at start +
offset k, so lateness never accumulates into drift). A frame whose successor is already due when
capture gets to it is dropped unproduced and counted, so a slow source or a blocked publisher
never makes capture fall behind the camera. Stamps are capture time (epoch ns, advanced by the
monotonic clock so they never go backwards); seq is renumbered from 0 for frames and for marks.
QoS defaults to ``live`` (frames congestion-control DROP): ``--qos`` or ``$PROCMEM_QOS`` override it.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import logging
import queue
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from procmem.errors import SchemaError
from procmem.runtime import SYSTEM_CLOCK, Clock
from procmem.services.service import Publish, Service
from procmem.services.sources import SPECS, Item, Source, StandbySource, open_source
from procmem.wire import keys
from procmem.wire.messages import DemoControl, Frame

log = logging.getLogger(__name__)

REPORT_S = 5.0
"""Seconds between progress log lines."""


@dataclass(slots=True)
class CaptureStats:
    """What capture did: published frames and marks, frames dropped late and by the source."""

    frames: int = 0
    controls: int = 0
    late: int = 0
    source_dropped: int = 0
    rejected: int = 0
    elapsed_s: float = 0.0

    def line(self) -> str:
        rate = self.frames / self.elapsed_s if self.elapsed_s > 0 else 0.0
        return (
            f"{self.frames} frames ({rate:.1f}/s), {self.controls} marks, "
            f"dropped {self.late} late + {self.source_dropped} by the source, {self.rejected} undecodable"
        )


class _Lookahead:
    """The source's items with a peek at the next frame's due time (to know if a frame is stale)."""

    def __init__(self, items: Iterator[Item]) -> None:
        self._items = items
        self._pending: collections.deque[Item] = collections.deque()

    def pop(self) -> Item | None:
        return self._pending.popleft() if self._pending else next(self._items, None)

    def next_frame_offset(self) -> int | None:
        for item in self._pending:
            if item.kind == "frame":
                return item.offset_ns
        for item in self._items:
            self._pending.append(item)
            if item.kind == "frame":
                return item.offset_ns
        return None


PREFETCH = 8
"""Items a reader thread keeps ready: opening a recording and decompressing its first chunk takes
longer than a few frame periods (docs/capture.md) and would drop frames at every loop."""


def prefetched(items: Iterator[Item], stop: threading.Event, depth: int = PREFETCH) -> Iterator[Item]:
    """``items`` read ahead on a thread (the slow reads run while earlier frames wait for their
    deadlines); an exception in the reader is raised here, in order."""
    ready: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=depth)

    def offer(entry: tuple[str, Any]) -> bool:
        while not stop.is_set():
            try:
                ready.put(entry, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def read() -> None:
        try:
            for item in items:
                if not offer(("item", item)):
                    return
        except BaseException as exc:  # handed to the consumer, which raises it
            offer(("error", exc))
            return
        offer(("end", None))

    threading.Thread(target=read, name="capture-reader", daemon=True).start()
    while not stop.is_set():
        try:
            kind, value = ready.get(timeout=0.1)
        except queue.Empty:
            continue
        if kind == "error":
            raise value
        if kind == "end":
            return
        yield value


def looped(source: Source, loop: bool) -> Iterator[Item]:
    """The source's items; with ``loop``, again and again, each pass one frame gap after the last."""
    base = 0
    while True:
        last = gap = 0
        previous: int | None = None
        frames = 0
        for item in source.items():
            frames += item.kind == "frame"
            if item.offset_ns is None:
                yield item
                continue
            if item.kind == "frame":
                gap = item.offset_ns - previous if previous is not None else gap
                previous = item.offset_ns
            last = item.offset_ns
            yield dataclasses.replace(item, offset_ns=base + item.offset_ns)
        if not loop or frames == 0:  # a pass without frames would loop its marks without end
            return
        base += last + max(gap, 1)


def stream(
    source: Source,
    publish: Publish,
    stop: threading.Event,
    report_s: float = REPORT_S,
    *,
    loop: bool = False,
    clock: Clock = SYSTEM_CLOCK,
) -> CaptureStats:
    """Publish ``source``'s items on their deadlines until it ends or ``stop`` is set.

    The schedule is anchored when the first timed item is ready (opening and the first read are
    not counted as lateness); stamps run from the epoch at start on the monotonic clock.
    """
    stats = CaptureStats()
    items = _Lookahead(prefetched(looped(source, loop), stop))
    clock0, epoch0 = clock.monotonic_ns(), clock.time_ns()
    schedule0: int | None = None
    next_report = clock0 + int(report_s * 1e9)
    last_frame = -1
    while not stop.is_set():
        item = items.pop()
        if item is None:
            break
        if stats.frames == stats.controls == 0 and item.kind != "control":
            # Every stream starts with a mark at frame_seq -1, so downstream sees seq restart at 0.
            reset = DemoControl(seq=0, stamp_ns=epoch0, command="reset", task=source.name, frame_seq=-1)
            publish(keys.DEMO_CONTROL, reset)
            stats.controls += 1
        if item.offset_ns is not None:
            successor = items.next_frame_offset() if item.kind == "frame" else None
            if schedule0 is None:
                schedule0 = clock.monotonic_ns() - item.offset_ns
            elif successor is not None and clock.monotonic_ns() >= schedule0 + successor:
                stats.late += 1
                continue
            wait_ns = schedule0 + item.offset_ns - clock.monotonic_ns()
            if wait_ns > 0 and clock.wait(stop, wait_ns / 1e9):
                break
        try:
            msg = item.produce()
        except SchemaError as exc:  # a damaged message in a recording: skip it, like a bad frame
            stats.rejected += 1
            if stats.rejected == 1:
                log.warning(
                    "capture: skipped a message %s can not decode (%s); counting further ones",
                    source.name,
                    exc,
                )
            continue
        now = clock.monotonic_ns()
        stamp = epoch0 + (now - clock0)
        if isinstance(msg, Frame):
            publish(keys.FRAME, dataclasses.replace(msg, seq=stats.frames, stamp_ns=stamp))
            last_frame = stats.frames
            stats.frames += 1
        else:
            mark = dataclasses.replace(msg, seq=stats.controls, stamp_ns=stamp, frame_seq=last_frame)
            publish(keys.DEMO_CONTROL, mark)
            stats.controls += 1
        if now >= next_report:
            stats.elapsed_s, stats.source_dropped = (now - clock0) / 1e9, source.dropped
            log.info("capture: %s", stats.line())
            next_report = now + int(report_s * 1e9)
    stats.elapsed_s = (clock.monotonic_ns() - clock0) / 1e9
    stats.source_dropped = source.dropped
    return stats


class CaptureService(Service):
    """A source on the bus: frames on ``frame`` and marks on ``demo/control``, on their deadlines."""

    name = "capture"
    outputs = (keys.FRAME, keys.DEMO_CONTROL)
    qos = "live"  # a camera does not wait: frames congestion-control DROP unless told otherwise

    def __init__(
        self, source: Source, report_s: float = REPORT_S, *, loop: bool = False, clock: Clock = SYSTEM_CLOCK
    ) -> None:
        self.source, self.report_s, self.loop, self.clock = source, report_s, loop, clock
        self.stats = CaptureStats()

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--source", required=True, metavar="SRC", help=SPECS)
        parser.add_argument(
            "--fps", type=float, help="frame rate (default 30; mcap: the recorded timing unless given)"
        )
        parser.add_argument("--loop", action="store_true", help="start a finite source again when it ends")
        parser.add_argument(
            "--report-s",
            type=float,
            default=REPORT_S,
            help=f"seconds between progress lines (default {REPORT_S:g})",
        )

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> CaptureService:
        return cls(open_source(args.source, args.fps), args.report_s, loop=args.loop)

    def produce(self, publish: Publish, stop: threading.Event) -> None:
        """Stream the source until it ends; a standby source (``none``) holds the token until stopped."""
        log.info("capture: %s -> %s", self.source.name, keys.FRAME.suffix)
        self.stats = stream(self.source, publish, stop, self.report_s, loop=self.loop, clock=self.clock)
        if isinstance(self.source, StandbySource):
            stop.wait()
        log.info("capture: stopped after %s", self.stats.line())

    def close(self) -> None:
        self.source.close()


SERVICE = CaptureService
