"""Health for the launcher: liveliness tokens on the bus, or a healthcheck command.

The launcher keeps one Zenoh client session of its own, opened as soon as the router's port
accepts connections, with a liveliness subscriber (with history) on ``procmem/*/alive/*``.
Tokens are kept in a set, so a duplicated PUT (zenoh#2071, seen about 1 run in 4-8 with a
history subscriber) is harmless; a DELETE (a process died) arrives within milliseconds.
"""

from __future__ import annotations

import contextlib
import logging
import socket
import subprocess
import threading
from typing import Any

from procmem.errors import TransportError
from procmem.launcher.model import Healthcheck
from procmem.settings import BusConfig
from procmem.wire import keys

log = logging.getLogger(__name__)

ALIVE_ALL = f"{keys.ROOT}/*/alive/*"


def port_open(endpoint: str, timeout_s: float = 0.2) -> bool:
    """Whether ``tcp/HOST:PORT`` (or ``tls/``, TCP underneath) accepts a connection (others: assume yes)."""
    proto, _, address = endpoint.partition("/")
    if proto not in ("tcp", "tls"):
        return True
    host, _, port = address.rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            return True
    except (OSError, ValueError):
        return False


class AliveWatcher:
    """The set of liveliness tokens visible on the bus ``cfg`` reaches."""

    def __init__(self, cfg: BusConfig) -> None:
        self.cfg = cfg
        self._alive: set[str] = set()
        self._lock = threading.Lock()
        self._opening = threading.Lock()
        self._session: Any = None
        self._subscriber: Any = None

    def _ensure_session(self) -> bool:
        """Open the session once the router is reachable; False while it is not (yet)."""
        with self._opening:
            return self._session is not None or self._open()

    def _open(self) -> bool:
        if not any(port_open(e) for e in self.cfg.connect):
            return False
        import zenoh

        from procmem.bus import open_session

        try:
            self._session = open_session(self.cfg, "launcher")
        except TransportError as exc:
            log.debug("health watcher: %s", exc)
            return False

        def on_token(sample: zenoh.Sample) -> None:
            with self._lock:
                if sample.kind == zenoh.SampleKind.PUT:
                    self._alive.add(str(sample.key_expr))
                else:
                    self._alive.discard(str(sample.key_expr))

        self._subscriber = self._session.liveliness().declare_subscriber(ALIVE_ALL, on_token, history=True)
        return True

    def is_alive(self, namespace: str, service: str) -> bool:
        if not self._ensure_session():
            return False
        with self._lock:
            return keys.alive_key(namespace, service) in self._alive

    def close(self) -> None:
        if self._subscriber is not None:
            with contextlib.suppress(Exception):  # the router may already be gone
                self._subscriber.undeclare()
        if self._session is not None:
            self._session.close()
        self._session = self._subscriber = None


def tokens_on_bus(cfg: BusConfig, timeout_s: float = 2.0) -> set[str]:
    """The liveliness tokens a fresh session sees now (empty if nothing answers at ``cfg.connect``)."""
    from procmem.bus import open_session

    try:
        session = open_session(cfg, "launcher")
    except TransportError:
        return set()
    try:
        replies = session.liveliness().get(ALIVE_ALL, timeout=timeout_s)
        return {str(r.ok.key_expr) for r in replies if r.ok is not None}
    finally:
        session.close()


def check(health: Healthcheck, watcher: AliveWatcher, env: dict[str, str], cwd: str) -> bool:
    """One health probe: the liveliness token for ``procmem health`` tests, else run the test."""
    if health.alive is not None:
        return watcher.is_alive(health.namespace, health.alive)
    try:
        done = subprocess.run(
            health.argv, env=env, cwd=cwd, capture_output=True, timeout=health.timeout_s, check=False
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0
