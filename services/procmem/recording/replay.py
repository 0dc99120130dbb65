"""Replay MCAP recordings onto the bus: recorded timing, as fast as possible, or in lockstep.

Keys are republished byte for byte. Namespaces: a recorded key ``procmem/<recorded-ns>/<suffix>``
is published as ``procmem/<target-ns>/<suffix>`` (the bus's namespace), then ``remap`` rules
(``FROM=TO`` key prefixes, relative ones under ``procmem/<target-ns>/``) apply; keys outside
``procmem/`` keep their name. Files play one after another; in lockstep each is drained (the
pipeline has finished with all of it) before the next starts, since frame seqs restart per file.
"""

from __future__ import annotations

import logging
import secrets
import threading
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from procmem.bus import Bus
from procmem.errors import ConfigError, RecordingError, TransportError
from procmem.recording.lockstep import RESEND_S, REWINDS, AckGate, Rewind, Stopped, terminal_service
from procmem.recording.reader import Recording, open_recording
from procmem.runtime import SYSTEM_CLOCK, Clock
from procmem.wire import keys, streams
from procmem.wire.messages import DemoControl, Frame

log = logging.getLogger(__name__)

STALL_TIMEOUT_S = 60.0


@dataclass(frozen=True, slots=True)
class ReplayOptions:
    """The knobs of ``procmem replay`` (see ``docs/recording.md`` for the ros2 bag equivalents)."""

    rate: float = 1.0
    loop: bool = False
    start_s: float | None = None
    end_s: float | None = None
    keys: tuple[str, ...] = ()
    remap: tuple[tuple[str, str], ...] = ()
    lockstep: bool = False
    window: int = 1
    ack_from: str | None = None
    stall_timeout_s: float = STALL_TIMEOUT_S
    allow_truncated: bool = False

    def check(self) -> None:
        if self.rate < 0:
            raise ConfigError("--rate", self.rate, "must be >= 0 (0 = as fast as possible)")
        if self.window < 1:
            raise ConfigError("--window", self.window, "must be >= 1")
        if self.start_s is not None and self.start_s < 0:
            raise ConfigError("--start", self.start_s, "must be >= 0")
        if self.start_s is not None and self.end_s is not None and self.end_s < self.start_s:
            raise ConfigError("--end", self.end_s, f"is before --start {self.start_s}")


@dataclass
class ReplayStats:
    """What a replay published."""

    messages: int = 0
    bytes: int = 0
    seconds: float = 0.0
    frames: int = 0
    controls: int = 0
    passes: int = 0
    rewinds: int = 0
    """Files played again from their start because a service restarted (lockstep)."""
    terminal: str | None = None
    per_key: dict[str, int] = field(default_factory=dict)


def parse_remap(text: str) -> tuple[str, str]:
    """``FROM=TO`` -> (FROM, TO), both key prefixes without wildcards."""
    src, sep, dst = text.partition("=")
    src, dst = src.strip("/"), dst.strip("/")
    if not sep or not src or not dst or "*" in src + dst:
        raise ConfigError("--remap", text, "use FROM=TO with plain key prefixes, e.g. frame=camera2/frame")
    return src, dst


class KeyMap:
    """Recorded key -> published key: namespace first, then the remap rules (first match wins)."""

    def __init__(self, namespace: str, remap: Iterable[tuple[str, str]]) -> None:
        self.namespace = namespace
        self.rules = [(self._absolute(s), self._absolute(d)) for s, d in remap]
        self._cache: dict[str, str] = {}

    def _absolute(self, key: str) -> str:
        return key if key.startswith(f"{keys.ROOT}/") else f"{keys.ROOT}/{self.namespace}/{key}"

    def __call__(self, recorded: str) -> str:
        if recorded not in self._cache:
            parts = recorded.split("/", 2)
            key = (
                f"{keys.ROOT}/{self.namespace}/{parts[2]}"
                if len(parts) == 3 and parts[0] == keys.ROOT
                else recorded
            )
            for src, dst in self.rules:
                if key == src or key.startswith(src + "/"):
                    key = dst + key[len(src) :]
                    break
            self._cache[recorded] = key
        return self._cache[recorded]


def key_filter(exprs: Iterable[str]) -> list[str] | None:
    """Recorded-key expressions: relative ones match under any recorded namespace."""
    out = [e if e.startswith(f"{keys.ROOT}/") else f"{keys.ROOT}/*/{e}" for e in exprs]
    return out or None


Source = str | Path | Recording


def open_all(paths: Iterable[Source], allow_truncated: bool) -> list[Recording]:
    """Open every file before anything is published, so a bad one fails the replay up front."""
    recs = []
    for path in paths:
        rec = path if isinstance(path, Recording) else open_recording(path)
        if rec.truncated and not allow_truncated:
            raise RecordingError(
                f"{path}: truncated MCAP file (its recorder did not finish it); "
                "pass --allow-truncated to replay its complete chunks"
            )
        recs.append(rec)
    if not recs:
        raise ConfigError("FILE", "", "give at least one recording")
    return recs


def replay(
    bus: Bus,
    paths: Iterable[Source],
    options: ReplayOptions = ReplayOptions(),
    stop: threading.Event | None = None,
    clock: Clock = SYSTEM_CLOCK,
) -> ReplayStats:
    """Publish the recordings on ``bus``; returns when done (or when ``stop`` is set)."""
    options.check()
    stop = stop or threading.Event()
    recs = open_all(paths, options.allow_truncated)
    keymap = KeyMap(bus.cfg.namespace, options.remap)
    stats = ReplayStats()
    gate = None
    if options.lockstep:
        stats.terminal = terminal_service(bus, options.ack_from, min(RESEND_S, options.stall_timeout_s))
        gate = AckGate(bus, stats.terminal, options.stall_timeout_s, stop)
    began = clock.monotonic_ns()
    session = secrets.token_hex(4)
    try:
        while not stop.is_set():
            for index, rec in enumerate(recs):
                if stop.is_set():
                    break
                stream = f"replay-{session}/{stats.passes}/{index}"
                if gate is None:
                    _play(bus, rec, options, keymap, None, stats, stop, clock, streams.Tag(stream))
                else:
                    _lockstep(bus, rec, options, keymap, gate, stats, stop, clock, stream)
            stats.passes += 1
            if not options.loop:
                break
    except Stopped:
        pass
    finally:
        if gate is not None:
            gate.close()
        stats.seconds = (clock.monotonic_ns() - began) / 1e9
    return stats


def _lockstep(
    bus: Bus,
    rec: Recording,
    options: ReplayOptions,
    keymap: KeyMap,
    gate: AckGate,
    stats: ReplayStats,
    stop: threading.Event,
    clock: Clock,
    stream: str,
) -> None:
    """One file in lockstep, played again from its start (the next attempt) after a restart."""
    for attempt in range(REWINDS + 1):
        tag = streams.Tag(stream, attempt, lossless=True)
        try:
            _play(bus, rec, options, keymap, gate, stats, stop, clock, tag)
            return
        except Rewind as why:
            if attempt == REWINDS:
                raise TransportError(
                    f"lockstep: {rec.path}: gave up after {REWINDS} rewinds ({why})"
                ) from None
            log.warning("lockstep: %s; playing %s again from its start", why, rec.path)
            stats.rewinds += 1
            gate.restored()


def _play(
    bus: Bus,
    rec: Recording,
    options: ReplayOptions,
    keymap: KeyMap,
    gate: AckGate | None,
    stats: ReplayStats,
    stop: threading.Event,
    clock: Clock,
    tag: streams.Tag,
) -> None:
    """One pass over one file, every sample tagged with its stream run."""
    ns = bus.cfg.namespace
    frame_key, control_key = keys.FRAME.key(ns), keys.DEMO_CONTROL.key(ns)
    origin = rec.start_ns or 0
    lo = None if options.start_s is None else origin + int(options.start_s * 1e9)
    hi = None if options.end_s is None else origin + int(options.end_s * 1e9)
    if gate is not None:
        gate.start_run(tag)
    t0: tuple[float, int] | None = None
    for msg in rec.messages(key_filter(options.keys), lo, hi):
        if stop.is_set():
            return
        key = keymap(msg.key)
        mark = rec.decoded(msg, DemoControl) if gate is not None and key == control_key else None
        seq = mark.seq if mark is not None else None
        if gate is not None:
            if key == frame_key:
                seq = rec.decoded(msg, Frame).seq
                gate.before_frame(seq, options.window)
        elif options.rate > 0:
            if t0 is None:
                t0 = (clock.monotonic_ns(), msg.log_time_ns)
            due = t0[0] + (msg.log_time_ns - t0[1]) / options.rate
            delay = (due - clock.monotonic_ns()) / 1e9
            if delay > 0 and clock.wait(stop, delay):
                return
        topic = keys.topic_for_key(key)
        qos: keys.QosClass = "lossless" if gate is not None or topic is None else topic.qos
        bus.put(key, msg.payload, msg.encoding, qos, tag.of(seq))
        if gate is not None and mark is not None:
            gate.sent_control(mark.frame_seq)
        stats.messages += 1
        stats.bytes += len(msg.payload)
        stats.frames += key == frame_key
        stats.controls += key == control_key
        stats.per_key[key] = stats.per_key.get(key, 0) + 1
    if gate is not None:
        gate.drain()
