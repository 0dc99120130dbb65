"""Record bus traffic into MCAP: the exact bytes of every procmem-encoded sample, per key.

Zenoh callbacks only stamp and queue a sample; one writer loop appends them in arrival order,
so log times never decrease and the file's order is its log-time order. The writer closes a
chunk at least every ``flush_every_s`` seconds: a recorder killed mid-run leaves every sample
up to its last flush readable. Samples that are not procmem messages are skipped and counted.
"""

from __future__ import annotations

import collections
import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from procmem.bus import Bus
from procmem.errors import SchemaError
from procmem.recording.writer import RecordingWriter
from procmem.wire import codec, keys, messages, streams

log = logging.getLogger(__name__)

FLUSH_EVERY_S = 0.5

Also = Callable[[RecordingWriter, str, bytes, str, int], None]
"""Writes more channels for a recorded sample (key, payload, encoding, log time): Foxglove twins."""


@dataclass
class RecordStats:
    """What a recording run wrote, per key, and what it skipped."""

    path: Path
    seconds: float = 0.0
    counts: collections.Counter[str] = field(default_factory=collections.Counter)
    bytes: collections.Counter[str] = field(default_factory=collections.Counter)
    skipped: collections.Counter[str] = field(default_factory=collections.Counter)
    no_twins: collections.Counter[str] = field(default_factory=collections.Counter)
    """Recorded messages the ``also`` writer rejected (they do not decode), per key."""
    repeats: int = 0
    """Samples not written because they repeat one of the same key, stream and seq (a stream
    played again after a restart)."""

    @property
    def messages(self) -> int:
        return sum(self.counts.values())


def resolve_exprs(exprs: list[str] | None, namespace: str) -> list[str]:
    """Absolute key expressions: ``procmem/...`` as given, anything else under the namespace."""
    if not exprs:
        return [f"{keys.ROOT}/{namespace}/**"]
    return [e if e.startswith(f"{keys.ROOT}/") else f"{keys.ROOT}/{namespace}/{e}" for e in exprs]


def subscription(exprs: list[str], namespace: str) -> str:
    """One key expression covering ``exprs``.

    Zenoh runs each subscription's callbacks on its own thread, so samples of two subscriptions
    can be queued out of publication order; one subscription (filtered here) keeps the order.
    """
    if len(exprs) == 1:
        return exprs[0]
    prefix = f"{keys.ROOT}/{namespace}/"
    return f"{prefix}**" if all(e.startswith(prefix) for e in exprs) else f"{keys.ROOT}/**"


def is_procmem(encoding: str) -> bool:
    """Does the sample carry a procmem message encoding of a known type?"""
    try:
        name, _major = codec.parse_encoding(encoding)
    except SchemaError:
        return False
    return name in messages.BY_SCHEMA


def record(
    bus: Bus,
    path: str | Path,
    stop: threading.Event,
    key_exprs: list[str] | None = None,
    duration_s: float | None = None,
    flush_every_s: float = FLUSH_EVERY_S,
    also: Also | None = None,
) -> RecordStats:
    """Record until ``stop`` is set or ``duration_s`` has passed; the file is always finished.

    Without ``key_exprs`` everything under ``procmem/<ns>/`` is recorded except the lockstep
    acks (``ack/**``: protocol traffic, which a replay must not republish). ``also`` is called
    after each recorded sample (``record --foxglove`` writes its twins with it).
    """
    from procmem.recording.reader import key_matcher

    exprs = resolve_exprs(key_exprs, bus.cfg.namespace)
    wanted = key_matcher(exprs)
    ack_prefix = f"{keys.ROOT}/{bus.cfg.namespace}/ack/"
    samples: queue.SimpleQueue[tuple[str, bytes, str, int]] = queue.SimpleQueue()

    stats = RecordStats(Path(path))
    seen: set[tuple[str, str, int]] = set()

    def listener(key: str, payload: bytes, encoding: str, tag: streams.Tag | None) -> None:
        if not wanted(key):
            return
        if tag is not None and tag.seq is not None:  # a stream played again repeats its messages
            ident = (key, tag.stream, tag.seq)
            if ident in seen:
                stats.repeats += 1
                return
            seen.add(ident)
        samples.put((key, payload, encoding, time.time_ns()))

    with RecordingWriter(path) as writer:
        writer.flush()  # the header reaches the disk at once: an early crash leaves an MCAP file
        subscriber = bus.listen_tagged(subscription(exprs, bus.cfg.namespace), listener)
        bus.alive()
        log.info("recording %s to %s", ", ".join(exprs), path)
        began = time.monotonic()
        deadline = None if duration_s is None else began + duration_s
        last_flush, last_ns = began, 0
        sequences: collections.Counter[str] = collections.Counter()
        try:
            while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
                try:
                    item = samples.get(timeout=0.05)
                except queue.Empty:
                    item = None
                if item is not None:
                    last_ns = _write(writer, stats, sequences, item, last_ns, ack_prefix, key_exprs, also)
                if time.monotonic() - last_flush >= flush_every_s:
                    writer.flush()
                    last_flush = time.monotonic()
        finally:
            subscriber.undeclare()
            while not samples.empty():  # what arrived before the undeclare is kept
                last_ns = _write(
                    writer, stats, sequences, samples.get(), last_ns, ack_prefix, key_exprs, also
                )
            stats.seconds = time.monotonic() - began
    return stats


def _write(
    writer: RecordingWriter,
    stats: RecordStats,
    sequences: collections.Counter[str],
    item: tuple[str, bytes, str, int],
    last_ns: int,
    ack_prefix: str,
    explicit: list[str] | None,
    also: Also | None,
) -> int:
    key, payload, encoding, received_ns = item
    if not is_procmem(encoding) or (not explicit and key.startswith(ack_prefix)):
        stats.skipped[key] += 1
        if stats.skipped[key] == 1:
            log.info("skipping %s (%s): not recorded; counting further ones", key, encoding or "no encoding")
        return last_ns
    log_ns = max(received_ns, last_ns)
    writer.write(key, payload, encoding, log_time_ns=log_ns, publish_time_ns=log_ns, sequence=sequences[key])
    sequences[key] += 1
    stats.counts[key] += 1
    stats.bytes[key] += len(payload)
    if also is not None:
        try:
            also(writer, key, payload, encoding, log_ns)
        except SchemaError as exc:
            stats.no_twins[key] += 1
            if stats.no_twins[key] == 1:
                log.warning("%s: recorded, but no twins (%s); counting further ones", key, exc)
    return log_ns
