"""Shared fixtures: a real Zenoh router process on a free loopback port, and bus configs for it."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from procmem.settings import free_port

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).resolve().parent / "fixtures"


def procmem_cmd(*args: str) -> list[str]:
    """The command line of ``procmem ARGS`` with this interpreter."""
    return [sys.executable, "-m", "procmem", *args]


def round_trip(bus: Any, key: str) -> None:
    """A get on ``key`` answered by the service there: everything this session declared before
    (subscribers, publishers) has reached the router, and that service has heard of it, since the
    query travels after the declarations on the same links. Waits on the reply, never on the clock."""
    assert bus.query(key), f"nothing answered on {key}"


def wait_port(port: int, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise TimeoutError(f"nothing listening on 127.0.0.1:{port}")


class Router:
    """A ``procmem run router`` process; ``endpoint`` is what clients connect to."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.endpoint = f"tcp/127.0.0.1:{port}"
        self.proc = subprocess.Popen(
            procmem_cmd("run", "router", "-l", self.endpoint),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env={**os.environ, "PROCMEM_LOG": "warning"},
        )
        wait_port(port)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture
def router() -> Iterator[Router]:
    """A fresh router per test, so tests never see each other's traffic."""
    r = Router(free_port())
    yield r
    r.stop()


@pytest.fixture
def bus_cfg(router: Router):  # type: ignore[no-untyped-def]
    """A client BusConfig for the test's router (deterministic QoS, namespace 'test')."""
    from procmem.bus import BusConfig

    return BusConfig(connect=(router.endpoint,), namespace="test")
