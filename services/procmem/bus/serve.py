"""Running a Service on the bus: one entry for every process, one loop, one policy for bad input.

``run_service`` is how every ``procmem run <process>`` starts (router and capture included): one
OpenCV thread, signals that stop cleanly, the service built (and its model or database checked)
before it announces itself alive, one line and an exit status for an error. ``serve`` runs it: a
service with inputs gets one inbox merging its subscriptions in arrival order, each payload decoded
as the message type its key carries (``keys.message_on``), anything else rejected, logged once per
kind and counted while the service keeps serving; a service without inputs runs its ``produce``.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import logging
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

import zenoh

from procmem import runtime
from procmem.bus.session import Bus, Inbox, OnQuery
from procmem.errors import ProcmemError, SchemaError
from procmem.services.service import Output, Service
from procmem.settings import BusConfig
from procmem.wire import codec, keys
from procmem.wire.messages import Ack, ReplyError

log = logging.getLogger(__name__)

STOP_POLL_S = 0.1
"""How often the serve loop looks at the stop event while its inbox is empty."""
ZENOH_LOG_LEVEL = "error"
"""Zenoh's own log in a service process (to its stdout, the service's log) unless RUST_LOG says otherwise."""


class Rejections:
    """Counts rejected payloads per kind and logs the first of each kind."""

    def __init__(self, service: str) -> None:
        self.service = service
        self.counts: collections.Counter[str] = collections.Counter()

    def add(self, key: str, error: Exception, seq: int | None = None) -> str:
        """Count ``error`` by kind (a SchemaError's kind, else its class name); log the first of each
        kind with the key and seq; returns the kind."""
        kind = error.kind if isinstance(error, SchemaError) else type(error).__name__
        self.counts[kind] += 1
        if self.counts[kind] == 1:
            at = "" if seq is None else f" seq {seq}"
            log.warning(
                "%s: rejected a message on %s%s (%s): %s; counting further ones",
                self.service,
                key,
                at,
                kind,
                error if isinstance(error, ProcmemError) else repr(error),
            )
        return kind

    @property
    def total(self) -> int:
        return sum(self.counts.values())


@dataclass
class Progress:
    """The last Ack a service published, answered to ``get`` on its ack key (replay's baseline)."""

    last: Ack | None = None

    def answer(self, key: str) -> OnQuery:
        def on_query(_key: str, _parameters: str) -> tuple[str, Any]:
            return key, self.last if self.last is not None else ReplyError(error="no message handled yet")

        return on_query


def stop_on_signals() -> threading.Event:
    """An event set by SIGINT or SIGTERM, so loops end cleanly instead of by traceback."""
    stop = threading.Event()

    def handler(signum: int, frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def _answers(bus: Bus, service: Service, rejections: Rejections) -> OnQuery:
    """``service.answer`` on absolute keys; a bad query is counted and answered as an error."""
    prefix = bus.key("")

    def on_query(key: str, parameters: str) -> tuple[str, Any]:
        try:
            reply_key, msg = service.answer(key[len(prefix) :], parameters)
        except ProcmemError as exc:
            rejections.add(key, exc)
            raise
        return bus.key(reply_key), msg

    return on_query


def serve(service: Service, cfg: BusConfig, stop: threading.Event) -> Rejections:
    """Run ``service`` on the bus until ``stop`` is set (or, without inputs, until it is done);
    closes the service whatever happens. Returns the rejection counts."""
    rejections = Rejections(service.process)
    try:
        with Bus(cfg, service.name) as bus:
            for topic in service.outputs:
                bus.publisher(topic)
            inbox = _subscribe(bus, service) if service.inputs else None
            progress = _acks(bus, service) if service.inputs else None
            if service.queryable is not None:
                bus.answer(bus.key(service.queryable), _answers(bus, service, rejections))
            bus.alive(service.process)  # last: whoever sees the token can use everything declared above
            where = cfg.listen if cfg.mode == "router" else cfg.connect
            log.info(
                "%s: ready on %s (namespace %s, qos %s)",
                service.process,
                ", ".join(where),
                cfg.namespace,
                cfg.qos,
            )
            if inbox is None or progress is None:
                service.produce(bus.publish, stop)
            else:
                _loop(bus, service, inbox, progress, rejections, stop)
    finally:
        service.close()
    return rejections


def _subscribe(bus: Bus, service: Service) -> Inbox:
    cfg = bus.cfg
    ring = frozenset(t.key(cfg.namespace) for t in keys.TOPICS if t.qos == "stream" and cfg.qos == "live")
    inbox = Inbox(ring_keys=ring)
    bus.subscribe([bus.key(s) for s in service.inputs], inbox)
    return inbox


def _acks(bus: Bus, service: Service) -> Progress:
    """The ack publisher and the queryable answering the last ack (lockstep's baseline)."""
    ack_key = keys.ack_key(bus.cfg.namespace, service.process)
    bus.declare_publisher(ack_key)
    progress = Progress()
    bus.answer(ack_key, progress.answer(ack_key))
    return progress


def _loop(
    bus: Bus,
    service: Service,
    inbox: Inbox,
    progress: Progress,
    rejections: Rejections,
    stop: threading.Event,
) -> None:
    ack_key = keys.ack_key(bus.cfg.namespace, service.process)
    prefix = bus.key("")
    handled = 0
    run: str | None = None
    dropped: collections.Counter[str] = collections.Counter()
    """Inputs of the current stream run not handled, by reason (what acks report)."""
    attempts: dict[str, int] = {}
    """The latest attempt seen at each stream."""
    stale = 0
    while not stop.is_set():
        item = inbox.get_tagged(timeout=STOP_POLL_S)
        if item is None:
            continue
        key, payload, encoding, tag = item
        suffix = key[len(prefix) :]
        if tag is not None:
            if tag.attempt < attempts.get(tag.stream, 0):
                stale += 1  # an abandoned attempt at a stream played again: its results are not wanted
                continue
            attempts[tag.stream] = tag.attempt
        if (tag.run if tag is not None else None) != run:
            run = tag.run if tag is not None else None
            dropped.clear()
        if tag is not None and tag.seq is not None and not service.takes(suffix, tag.seq):
            continue  # another replica's share
        service.current = tag
        outputs, ack, kind = handle_payload(service, suffix, payload, encoding, rejections)
        if kind is not None:
            dropped[f"rejected:{kind}"] += 1
        for topic, out in outputs:
            bus.publish(topic, out, tag.of(getattr(out, "seq", None)) if tag is not None else None)
        if ack is not None:
            losses = {**service.drops(), **dropped}
            if inbox.dropped[run]:
                losses["qos"] = inbox.dropped[run]
            ack = dataclasses.replace(ack, stream=run, qos=bus.cfg.qos, dropped=losses)
            bus.publish_to(ack_key, ack, tag.of(None) if tag is not None else None)
            progress.last = ack
        handled += 1
    log.info(
        "%s: stopped after %d messages; rejected %d %s; dropped %d frames (live QoS); skipped %d of "
        "abandoned attempts",
        service.process,
        handled,
        rejections.total,
        dict(rejections.counts),
        inbox.dropped.total(),
        stale,
    )


def handle_payload(
    service: Service, suffix: str, payload: bytes, encoding: str, rejections: Rejections
) -> tuple[list[Output], Ack | None, str | None]:
    """One input, as ``serve`` takes it: decoded as its key's type, handled, acknowledged. Any
    exception is a rejection (counted, first of each kind logged; its kind returned third), and a
    rejected message is still acknowledged where its seq can be read. Never raises."""
    msg = None
    expected = keys.message_on(suffix)
    try:
        msg = codec.decode(payload, encoding, expected)
        return service.handle(suffix, msg), service.ack(suffix, msg), None
    except Exception as exc:  # one message never stops a service: count it, ack it, go on
        seq = codec.peek_seq(payload, expected)
        kind = rejections.add(suffix, exc, seq)
        return [], _rejected_ack(service, suffix, msg, seq), kind


def _rejected_ack(service: Service, suffix: str, msg: Any, seq: int | None) -> Ack | None:
    """The ack of a message that was rejected, so lockstep moves on (its seq read leniently)."""
    try:
        return service.ack_rejected(suffix, msg, seq)
    except Exception as exc:  # the service's state is beyond acknowledging: say so once, go on
        log.warning("%s: cannot acknowledge a rejected message on %s: %r", service.name, suffix, exc)
        return None


def wait_for(predicate: Any, timeout_s: float, interval_s: float = 0.02) -> bool:
    """Poll ``predicate`` until true or timeout (for start-up checks, never for data flow)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval_s)
    return bool(predicate())


def run_service(cls: type[Service], args: argparse.Namespace) -> int:
    """Entry of every service process: one OpenCV thread, signals, build, serve, one-line errors.

    The service is built from its parsed ``args`` before the bus is opened, so a missing model or
    a damaged database is reported before the service claims to be alive. Exit status: 0, or the
    error's ``exit_code`` (2: fix the command or what it points at; 1: a runtime failure).
    """
    runtime.one_opencv_thread()
    zenoh.init_log_from_env_or(ZENOH_LOG_LEVEL)  # a service's stdout is its log
    stop = stop_on_signals()
    try:
        cfg = cls.bus_config(args)
        serve(cls.from_args(args), cfg, stop)
    except ProcmemError as exc:
        print(f"procmem: error: {exc}", file=sys.stderr)
        return exc.exit_code
    return 0
