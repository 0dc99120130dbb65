"""The Zenoh shell: explicit session config, declared publishers and subscribers, clean shutdown.

Default topology: one router (``procmem run router``) listening on ``tcp/127.0.0.1:7447``, every
service a client of it, multicast scouting off. ``--connect``/``--listen``/``--config`` change it.
``serve`` runs a ``Service``: one inbox merges its subscriptions in arrival order, bad payloads
are logged once per kind and counted, and the service keeps serving.
"""

from __future__ import annotations

import collections
import contextlib
import json
import logging
import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import zenoh

from procmem.errors import ProcmemError, SchemaError, TransportError
from procmem.services.service import Service
from procmem.settings import (  # re-exported: services take their config from procmem.bus
    DEFAULT_ENDPOINT,
    BusConfig,
    add_bus_args,
    bus_config_from_args,
)
from procmem.wire import codec, keys
from procmem.wire.keys import Topic

log = logging.getLogger(__name__)

__all__ = [
    "DEFAULT_ENDPOINT",
    "BusConfig",
    "add_bus_args",
    "bus_config_from_args",
    "Bus",
    "Inbox",
    "serve",
    "run_service",
]

LIVE_RING = 2
"""Frames a live-mode subscriber keeps: the newest wins."""
LINGER_S = 0.2
"""How long a closing bus that published waits for its transmit queue to drain."""
CONNECT_RETRY = {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}
"""How a session retries its endpoints (at open, and after losing its router): soon after the router
(re)starts, and at least once a second; a client gives up at open after ``connect_timeout_ms``."""


def zenoh_config(cfg: BusConfig) -> zenoh.Config:
    """An explicit Zenoh config: only the paths procmem sets, on top of an optional file."""
    conf = zenoh.Config.from_file(cfg.config_file) if cfg.config_file else zenoh.Config()
    conf.insert_json5("mode", json.dumps(cfg.mode))
    if cfg.connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(cfg.connect)))
        conf.insert_json5("connect/retry", json.dumps(CONNECT_RETRY))
        if cfg.mode != "router":  # a router comes up without its peers and links to them when they do
            conf.insert_json5("connect/timeout_ms", json.dumps(cfg.connect_timeout_ms))
            conf.insert_json5("connect/exit_on_failure", "true")
    if cfg.listen or cfg.mode == "router":
        conf.insert_json5("listen/endpoints", json.dumps(list(cfg.listen or cfg.connect)))
        conf.insert_json5("listen/exit_on_failure", "true")
    conf.insert_json5("scouting/multicast/enabled", "false")
    # Peers find each other through the router's gossip and then link directly; without it a
    # router does not forward between two peers (they are assumed to be connected to each other).
    conf.insert_json5("scouting/gossip/enabled", json.dumps(cfg.mode in ("peer", "router")))
    conf.insert_json5("scouting/delay", "0")  # no scouting, so nothing to wait for at open
    return conf


def open_session(cfg: BusConfig) -> zenoh.Session:
    """Open a session or raise TransportError with one readable line."""
    zenoh.init_log_from_env_or("error")
    try:
        return zenoh.open(zenoh_config(cfg))
    except zenoh.ZError as exc:
        where = ", ".join(cfg.listen or cfg.connect)
        verb = "listen on" if cfg.mode == "router" else "connect to"
        reason = str(exc).splitlines()[0].split(" at /")[0]  # drop zenoh's Rust source location
        raise TransportError(f"cannot {verb} {where}: {reason}") from None


class Rejections:
    """Counts rejected payloads per kind and logs the first of each kind."""

    def __init__(self, service: str) -> None:
        self.service = service
        self.counts: collections.Counter[str] = collections.Counter()

    def add(self, key: str, error: ProcmemError) -> None:
        kind = error.kind if isinstance(error, SchemaError) else type(error).__name__
        self.counts[kind] += 1
        if self.counts[kind] == 1:
            log.warning(
                "%s: rejected a message on %s (%s): %s; counting further ones", self.service, key, kind, error
            )

    @property
    def total(self) -> int:
        return sum(self.counts.values())


@dataclass
class Inbox:
    """Arrival-ordered queue fed by Zenoh callbacks; ring-limited keys keep only their newest items."""

    ring_keys: frozenset[str] = frozenset()
    ring: int = LIVE_RING
    dropped: int = 0
    _items: collections.deque[tuple[str, bytes, str]] = field(default_factory=collections.deque)
    _cond: threading.Condition = field(default_factory=threading.Condition)

    def put(self, key: str, payload: bytes, encoding: str) -> None:
        with self._cond:
            if key in self.ring_keys:
                same = [i for i, item in enumerate(self._items) if item[0] == key]
                for i in reversed(same[: max(0, len(same) - self.ring + 1)]):  # oldest go
                    del self._items[i]
                    self.dropped += 1
            self._items.append((key, payload, encoding))
            self._cond.notify()

    def get(self, timeout: float) -> tuple[str, bytes, str] | None:
        with self._cond:
            if not self._items:
                self._cond.wait(timeout)
            return self._items.popleft() if self._items else None


class Bus:
    """One Zenoh session for one procmem program, with declared publishers and subscribers."""

    def __init__(self, cfg: BusConfig, name: str) -> None:
        self.cfg, self.name = cfg, name
        self.session: zenoh.Session | None = None
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._declared: list[Any] = []

    def __enter__(self) -> Bus:
        self.session = open_session(self.cfg)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Undeclare everything in reverse order, then close the session.

        Zenoh has no flush and closing drops what is still queued for sending, so a bus that
        published lingers ``LINGER_S`` first (a 1.5 MB frame put just before close was otherwise
        lost in about 1 run of 4).
        """
        if self._publishers:
            time.sleep(LINGER_S)
        for entity in reversed(self._declared):
            with contextlib.suppress(zenoh.ZError):  # already gone with a dead link
                entity.undeclare()
        self._declared.clear()
        self._publishers.clear()
        if self.session is not None:
            self.session.close()
            self.session = None

    def key(self, suffix: str) -> str:
        return f"{keys.ROOT}/{self.cfg.namespace}/{suffix}"

    def _session(self) -> zenoh.Session:
        if self.session is None:
            raise TransportError("bus is not open")
        return self.session

    def declare_publisher(self, key: str, qos: keys.QosClass = "lossless") -> zenoh.Publisher:
        """Declare (once) a publisher with the QoS of its class in this bus's mode."""
        if key not in self._publishers:
            live_stream = qos == "stream" and self.cfg.qos == "live"
            pub = self._session().declare_publisher(
                key,
                congestion_control=zenoh.CongestionControl.DROP
                if live_stream
                else zenoh.CongestionControl.BLOCK,
                priority=zenoh.Priority.DATA if qos == "stream" else zenoh.Priority.DATA_HIGH,
                reliability=zenoh.Reliability.BEST_EFFORT if live_stream else zenoh.Reliability.RELIABLE,
            )
            self._publishers[key] = pub
            self._declared.append(pub)
        return self._publishers[key]

    def publisher(self, topic: Topic) -> zenoh.Publisher:
        return self.declare_publisher(topic.key(self.cfg.namespace), topic.qos)

    def put(self, key: str, payload: bytes, encoding: str, qos: keys.QosClass = "lossless") -> None:
        """Publish raw bytes (replay uses this to republish recordings verbatim)."""
        self.declare_publisher(key, qos).put(payload, encoding=zenoh.Encoding(encoding))

    def publish(self, topic: Topic, msg: Any) -> None:
        payload, encoding = codec.encode(msg)
        self.publisher(topic).put(payload, encoding=zenoh.Encoding(encoding))

    def publish_to(self, key: str, msg: Any) -> None:
        """Publish a message on a key outside the topic table (acks)."""
        payload, encoding = codec.encode(msg)
        self.put(key, payload, encoding)

    def subscribe(self, key_exprs: list[str], inbox: Inbox) -> None:
        """Subscribe to absolute key expressions, all feeding one inbox in publication order."""

        def listener(sample: zenoh.Sample) -> None:
            inbox.put(str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding))

        # Run the listener on Zenoh's own receive thread (indirect=False): with the default, each
        # subscription gets its own Python thread and samples of different keys reach the inbox out
        # of publication order. The listener only appends under a lock, so it never blocks Zenoh.
        handler = zenoh.handlers.Callback(listener, indirect=False)
        for expr in key_exprs:
            self._declared.append(self._session().declare_subscriber(expr, handler))

    def serve_progress(self, key: str, progress: Progress) -> None:
        """Answer gets on ``key`` with the last Ack (or a ReplyError before the first one)."""
        from procmem.wire.messages import ReplyError

        def on_query(query: zenoh.Query) -> None:
            msg = progress.last if progress.last is not None else ReplyError(error="no message handled yet")
            payload, encoding = codec.encode(msg)
            query.reply(key, payload, encoding=zenoh.Encoding(encoding))

        self._declared.append(self._session().declare_queryable(key, on_query))

    def serve_queries(self, service: Service, rejections: Rejections) -> None:
        """Answer gets on the service's queryable key expression with ``service.answer``."""
        prefix = self.key("")

        def on_query(query: zenoh.Query) -> None:
            key = str(query.key_expr)
            try:
                reply_key, msg = service.answer(key[len(prefix) :], str(query.parameters))
            except ProcmemError as exc:
                rejections.add(key, exc)
                query.reply_err(str(exc))
                return
            payload, encoding = codec.encode(msg)
            query.reply(self.key(reply_key), payload, encoding=zenoh.Encoding(encoding))

        assert service.queryable is not None
        self._declared.append(self._session().declare_queryable(self.key(service.queryable), on_query))

    def alive(self) -> None:
        """Hold this program's liveliness token (``procmem/<ns>/alive/<name>``) until close."""
        token = self._session().liveliness().declare_token(keys.alive_key(self.cfg.namespace, self.name))
        self._declared.append(token)

    def alive_services(self, timeout_s: float = 2.0) -> set[str]:
        """Names of the procmem programs whose liveliness tokens are visible now."""
        replies = self._session().liveliness().get(keys.alive_key(self.cfg.namespace, "*"), timeout=timeout_s)
        return {str(r.ok.key_expr).rsplit("/", 1)[-1] for r in replies if r.ok is not None}


@dataclass
class Progress:
    """The last Ack a service published, answered to ``get`` on its ack key (replay's baseline)."""

    last: Any = None


def stop_on_signals() -> threading.Event:
    """An event set by SIGINT or SIGTERM, so loops end cleanly instead of by traceback."""
    stop = threading.Event()

    def handler(signum: int, frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def serve(service: Service, cfg: BusConfig, stop: threading.Event) -> Rejections:
    """Run ``service`` on the bus until ``stop`` is set; returns the rejection counts."""
    rejections = Rejections(service.name)
    with Bus(cfg, service.name) as bus:
        for topic in service.outputs:
            bus.publisher(topic)
        ack_key = keys.ack_key(cfg.namespace, service.name)
        bus.declare_publisher(ack_key)
        progress = Progress()
        bus.serve_progress(ack_key, progress)
        prefix = bus.key("")
        ring = frozenset(t.key(cfg.namespace) for t in keys.TOPICS if t.qos == "stream" and cfg.qos == "live")
        inbox = Inbox(ring_keys=ring)
        bus.subscribe([bus.key(s) for s in service.inputs], inbox)
        if service.queryable is not None:
            bus.serve_queries(service, rejections)
        bus.alive()
        log.info(
            "%s: ready on %s (namespace %s, %s)", service.name, ", ".join(cfg.connect), cfg.namespace, cfg.qos
        )
        handled = 0
        while not stop.is_set():
            item = inbox.get(timeout=0.1)
            if item is None:
                continue
            key, payload, encoding = item
            suffix = key[len(prefix) :]
            try:
                msg = codec.decode(payload, encoding)
                outputs = service.handle(suffix, msg)
            except ProcmemError as exc:
                rejections.add(key, exc)
                continue
            for topic, out in outputs:
                bus.publish(topic, out)
            ack = service.ack(suffix, msg)
            if ack is not None:
                bus.publish_to(ack_key, ack)
                progress.last = ack
            handled += 1
        service.close()
        log.info(
            "%s: stopped after %d messages; rejected %d %s; dropped %d stale frames",
            service.name,
            handled,
            rejections.total,
            dict(rejections.counts),
            inbox.dropped,
        )
    return rejections


def wait_for(predicate: Any, timeout_s: float, interval_s: float = 0.02) -> bool:
    """Poll ``predicate`` until true or timeout (for start-up checks, never for data flow)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval_s)
    return bool(predicate())


def run_service(build: Any, cfg: BusConfig) -> int:
    """Entry of every service process: one-thread numerics, signals, serve, one-line errors.

    ``build`` is a zero-argument callable returning the Service, called after start-up checks so
    that a missing model or database is reported before the service claims to be alive.
    """
    import cv2

    cv2.setNumThreads(1)
    stop = stop_on_signals()
    try:
        service = build()
        serve(service, cfg, stop)
    except ProcmemError as exc:
        log.error("%s", exc)
        print(f"procmem: error: {exc}", file=__import__("sys").stderr)
        return 1
    return 0
