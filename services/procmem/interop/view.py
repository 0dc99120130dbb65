"""``procmem view``: a live Foxglove WebSocket server fed by the bus, publishing the twins.

It subscribes to the keys that have twins, makes the same twins as ``procmem export foxglove``
(``twins.Twins``) and logs them on channels of foxglove-sdk's WebSocket server, so the Foxglove
app connects to a running pipeline (``ws://127.0.0.1:8765``) and shows it with the same layout.
Every twin channel of the namespace is advertised at start, before any data.

Frames are taken latest-only (a ring of two, like a live-mode service): a viewer that cannot keep
up shows fewer frames rather than falling behind, and never slows the pipeline down. Each client
gets at most ``BACKLOG`` queued messages (the oldest go first), so a slow network costs frames,
not memory. A message that does not decode is logged once per kind, counted, and skipped.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Any

from procmem.bus import Bus, BusConfig, Inbox, Rejections
from procmem.errors import ProcmemError, TransportError
from procmem.interop import require
from procmem.interop.twins import TwinChannel, Twins
from procmem.wire import codec, keys

log = logging.getLogger(__name__)

DEFAULT_PORT = 8765
"""Foxglove's default WebSocket port."""
BACKLOG = 64
"""Messages queued per client before the oldest are dropped (a 640x480 colour twin is 0.9 MB)."""
SERVER_NAME = "procmem"
VIEWED = (
    keys.FRAME,
    keys.HYPOTHESES,
    keys.OBSERVATION,
    keys.DEMO_CONTROL,
    keys.EXECUTION,
    keys.TASK_RECOGNIZED,
    keys.PROCEDURE_LEARNED,
)


@dataclass
class ViewStats:
    """What a view run received and sent."""

    received: int = 0
    sent: int = 0
    dropped_frames: int = 0
    rejected: int = 0


class Server:
    """foxglove-sdk's WebSocket server with one channel per twin topic, in its own context."""

    def __init__(self, host: str, port: int, channels: list[TwinChannel]) -> None:
        foxglove = require("foxglove")
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name=SERVER_NAME, host=host, port=port, context=self.context, message_backlog_size=BACKLOG
            )
        except Exception as exc:  # the SDK raises its own error type for a port in use
            raise TransportError(f"cannot serve Foxglove on {host}:{port}: {exc}") from None
        self._channels = {
            ch.topic: foxglove.Channel(
                ch.topic,
                schema=foxglove.Schema(name=ch.schema_name, encoding=ch.schema_encoding, data=ch.schema_data),
                message_encoding=ch.message_encoding,
                context=self.context,
            )
            for ch in channels
        }

    @property
    def port(self) -> int:
        return int(self.server.port)

    def url(self) -> str | None:
        return self.server.app_url()

    def log(self, topic: str, payload: bytes, log_time_ns: int) -> None:
        self._channels[topic].log(payload, log_time=log_time_ns)

    def stop(self) -> None:
        for channel in self._channels.values():
            channel.close()
        self.server.stop()


def view(
    cfg: BusConfig,
    stop: threading.Event,
    *,
    host: str = "127.0.0.1",
    port: int = DEFAULT_PORT,
    ready: Any = None,
) -> ViewStats:
    """Serve the twins of namespace ``cfg.namespace`` until ``stop`` is set.

    ``ready`` (optional) is called with the Server once it listens and the bus is subscribed.
    """
    twins = Twins()
    server = Server(host, port, twins.channels(cfg.namespace))
    stats = ViewStats()
    rejections = Rejections("view")
    frame_key = keys.FRAME.key(cfg.namespace)
    try:
        with Bus(cfg, "view") as bus:
            inbox = Inbox(ring_keys=frozenset({frame_key}))
            bus.subscribe([t.key(cfg.namespace) for t in VIEWED], inbox)
            bus.alive()
            if ready is not None:
                ready(server)
            while not stop.is_set():
                item = inbox.get(timeout=0.1)
                if item is None:
                    continue
                key, payload, encoding = item
                stats.received += 1
                topic = keys.topic_for_key(key)
                try:
                    msg = codec.decode(payload, encoding, expected=topic.message if topic else None)
                except ProcmemError as exc:
                    rejections.add(key, exc)
                    continue
                for twin in twins.of(key, msg, time.time_ns()):
                    server.log(twin.channel.topic, twin.payload, twin.log_time_ns)
                    stats.sent += 1
            stats.dropped_frames = inbox.dropped.total()
            stats.rejected = rejections.total
    finally:
        server.stop()
    return stats
