"""One Zenoh session per procmem program: explicit config, declared publishers and subscribers,
queries and liveliness, clean shutdown. Everything that talks to the bus goes through ``Bus``.

Default topology: one router (``procmem run router``) listening on ``tcp/127.0.0.1:7447``, every
service a client of it, multicast scouting off. ``--connect``/``--listen``/``--config`` change it.
"""

from __future__ import annotations

import collections
import contextlib
import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from procmem.errors import ConfigError, ProcmemError, TransportError
from procmem.settings import BusConfig
from procmem.wire import codec, keys, streams
from procmem.wire.keys import Topic

LIVE_RING = 2
"""Frames a live-mode subscriber keeps: the newest wins."""
LINGER_S = 0.2
"""How long a closing bus that published waits for its transmit queue to drain."""
CONNECT_RETRY = {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}
"""How a session retries its endpoints (at open, and after losing its router): soon after the router
(re)starts, and at least once a second; a client gives up at open after ``connect_timeout_ms``."""
QUERY_TIMEOUT_S = 5.0
"""How long a get waits for its replies."""

OnSample = Callable[[str, bytes, str], None]
"""A subscriber's callback: (key, payload, encoding) of each sample."""
OnTaggedSample = Callable[[str, bytes, str, "streams.Tag | None"], None]
"""A subscriber's callback that also takes the sample's stream tag."""
OnQuery = Callable[[str, str], tuple[str, Any]]
"""A queryable's answer to (key, parameters): (reply key, message); a ProcmemError is an error reply."""


def _config_file(path: str) -> zenoh.Config:
    """A Zenoh config file, or ConfigError naming it (Zenoh's own error would read "cannot connect")."""
    where = Path(path)
    if not where.exists():
        raise ConfigError("--zenoh-config", path, "no such file")
    if not where.is_file():
        raise ConfigError("--zenoh-config", path, "not a file")
    try:
        return zenoh.Config.from_file(path)
    except zenoh.ZError as exc:
        raise ConfigError("--zenoh-config", path, f"not a Zenoh JSON5 config: {_first_line(exc)}") from None


def _first_line(exc: Exception) -> str:
    return str(exc).splitlines()[0].split(" at /")[0] if str(exc) else type(exc).__name__  # no Rust location


def zenoh_config(cfg: BusConfig, program: str = "") -> zenoh.Config:
    """An explicit Zenoh config: only the paths procmem sets, on top of an optional file.

    On a secured bus the file is the identity's from ``procmem certs`` (``program``'s own unless
    ``cfg.identity`` says), with its TLS paths pointed at ``cfg.secure`` wherever that folder is.
    """
    if cfg.secure:
        from procmem.secure.config import identity_for, runtime_settings

        identity = cfg.identity or identity_for(program)
        path, settings = runtime_settings(Path(cfg.secure), identity, router=cfg.mode == "router")
        conf = _config_file(str(path))
        for key, value in settings.items():
            conf.insert_json5(key, value)
    else:
        conf = _config_file(cfg.config_file) if cfg.config_file else zenoh.Config()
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


def open_session(cfg: BusConfig, program: str = "") -> zenoh.Session:
    """Open a session, or raise ConfigError (bad config file) or TransportError with one readable line.

    ``program`` names the identity on a secured bus (see ``zenoh_config``).
    """
    zenoh.try_init_log_from_env()  # a command's stdout is its output: zenoh logs there only on RUST_LOG
    conf = zenoh_config(cfg, program)
    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:
        where = ", ".join(cfg.listen or cfg.connect)
        verb = "listen on" if cfg.mode == "router" else "connect to"
        raise TransportError(f"cannot {verb} {where}: {_first_line(exc)}") from None


Item = tuple[str, bytes, str, "streams.Tag | None"]
"""What an inbox holds: key, payload, encoding and the sample's stream tag."""


@dataclass
class Inbox:
    """Arrival-ordered queue fed by Zenoh callbacks; ring-limited keys keep only their newest items.

    The ring (live QoS) spares the samples of a lossless stream (a lockstep replay's): a live
    service keeps every one of them, so a replay never needs the services restarted in another
    mode. ``dropped`` counts what the ring threw away, per stream run (None: untagged samples).
    """

    ring_keys: frozenset[str] = frozenset()
    ring: int = LIVE_RING
    dropped: collections.Counter[str | None] = field(default_factory=collections.Counter)
    _items: collections.deque[Item] = field(default_factory=collections.deque)
    _cond: threading.Condition = field(default_factory=threading.Condition)

    def put(self, key: str, payload: bytes, encoding: str, tag: streams.Tag | None = None) -> None:
        with self._cond:
            if key in self.ring_keys and not (tag is not None and tag.lossless):
                same = [i for i, item in enumerate(self._items) if item[0] == key]
                for i in reversed(same[: max(0, len(same) - self.ring + 1)]):  # oldest go
                    old = self._items[i][3]
                    del self._items[i]
                    self.dropped[old.run if old is not None else None] += 1
            self._items.append((key, payload, encoding, tag))
            self._cond.notify()

    def get_tagged(self, timeout: float) -> Item | None:
        with self._cond:
            if not self._items:
                self._cond.wait(timeout)
            return self._items.popleft() if self._items else None

    def get(self, timeout: float) -> tuple[str, bytes, str] | None:
        item = self.get_tagged(timeout)
        return None if item is None else item[:3]


class Bus:
    """One Zenoh session for one procmem program, with declared publishers and subscribers."""

    def __init__(self, cfg: BusConfig, name: str) -> None:
        self.cfg, self.name = cfg, name
        self.session: zenoh.Session | None = None
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._declared: list[Any] = []

    def __enter__(self) -> Bus:
        self.session = open_session(self.cfg, self.name)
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

    def put(
        self,
        key: str,
        payload: bytes,
        encoding: str,
        qos: keys.QosClass = "lossless",
        tag: streams.Tag | None = None,
    ) -> None:
        """Publish raw bytes (replay uses this to republish recordings verbatim), with a stream tag."""
        self.declare_publisher(key, qos).put(
            payload, encoding=zenoh.Encoding(encoding), attachment=_attach(tag)
        )

    def publish(self, topic: Topic, msg: Any, tag: streams.Tag | None = None) -> None:
        payload, encoding = codec.encode(msg)
        self.publisher(topic).put(payload, encoding=zenoh.Encoding(encoding), attachment=_attach(tag))

    def publish_to(self, key: str, msg: Any, tag: streams.Tag | None = None) -> None:
        """Publish a message on a key outside the topic table (acks)."""
        payload, encoding = codec.encode(msg)
        self.put(key, payload, encoding, tag=tag)

    def listen(self, key_expr: str, on_sample: OnSample) -> zenoh.Subscriber:
        """Subscribe to an absolute key expression; ``on_sample`` runs on Zenoh's receive thread.

        Running it there (``indirect=False``) keeps samples of different keys in publication
        order: with Zenoh's default each subscription gets a Python thread of its own. So the
        callback must not block (queue the sample, or decode a small message). Undeclared at
        ``close``, or earlier by the caller.
        """

        def listener(sample: zenoh.Sample) -> None:
            on_sample(str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding))

        handler = zenoh.handlers.Callback(listener, indirect=False)
        subscriber = self._session().declare_subscriber(key_expr, handler)
        self._declared.append(subscriber)
        return subscriber

    def listen_tagged(self, key_expr: str, on_sample: OnTaggedSample) -> zenoh.Subscriber:
        """``listen``, with each sample's stream tag (its attachment) as a fourth argument."""

        def listener(sample: zenoh.Sample) -> None:
            tag = streams.parse(sample.attachment.to_string()) if sample.attachment is not None else None
            on_sample(str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding), tag)

        subscriber = self._session().declare_subscriber(
            key_expr, zenoh.handlers.Callback(listener, indirect=False)
        )
        self._declared.append(subscriber)
        return subscriber

    def subscribe(self, key_exprs: list[str], inbox: Inbox) -> None:
        """Subscribe to absolute key expressions, all feeding one inbox in publication order."""
        for expr in key_exprs:
            self.listen_tagged(expr, inbox.put)

    def answer(self, key_expr: str, on_query: OnQuery) -> None:
        """Answer gets on an absolute key expression with ``on_query`` (called on a Zenoh thread)."""

        def reply(query: zenoh.Query) -> None:
            try:
                key, msg = on_query(str(query.key_expr), str(query.parameters))
            except ProcmemError as exc:
                query.reply_err(str(exc))
                return
            payload, encoding = codec.encode(msg)
            query.reply(key, payload, encoding=zenoh.Encoding(encoding))

        self._declared.append(self._session().declare_queryable(key_expr, reply))

    def query(self, key_expr: str, parameters: str = "", timeout_s: float = QUERY_TIMEOUT_S) -> list[Any]:
        """The decoded replies to a get (error replies and undecodable ones are left out)."""
        out = []
        selector = f"{key_expr}?{parameters}" if parameters else key_expr
        for reply in self._session().get(selector, timeout=timeout_s):
            if reply.ok is None:
                continue
            with contextlib.suppress(ProcmemError):
                out.append(codec.decode(reply.ok.payload.to_bytes(), str(reply.ok.encoding)))
        return out

    def alive(self, name: str | None = None) -> None:
        """Hold this program's liveliness token (``procmem/<ns>/alive/<name>``, the bus's name unless
        ``name`` says: a replica's) until close."""
        key = keys.alive_key(self.cfg.namespace, name or self.name)
        token = self._session().liveliness().declare_token(key)
        self._declared.append(token)

    def alive_services(self, timeout_s: float = 2.0) -> set[str]:
        """Names of the procmem programs whose liveliness tokens are visible now."""
        replies = self._session().liveliness().get(keys.alive_key(self.cfg.namespace, "*"), timeout=timeout_s)
        return {str(r.ok.key_expr).rsplit("/", 1)[-1] for r in replies if r.ok is not None}


def _attach(tag: streams.Tag | None) -> str | None:
    return None if tag is None else tag.text()
