"""Services start in any order (podman runs no healthchecks) and outlive their router's restarts."""

from __future__ import annotations

import signal
import socket
import subprocess
from collections.abc import Iterator

import pytest

from tests.conftest import Router, free_port, procmem_cmd

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds

HEALTH_S = "30"


def healthy(service: str, endpoint: str) -> bool:
    done = subprocess.run(
        procmem_cmd("health", service, "-e", endpoint, "--timeout", HEALTH_S), capture_output=True, text=True
    )
    return done.returncode == 0


@pytest.fixture
def voting_first() -> Iterator[tuple[subprocess.Popen[bytes], int]]:
    """``procmem run voting`` on a port where no router listens yet; yields once it tried to connect."""
    port = free_port()
    with socket.socket() as stand_in:  # accepts the service's first attempt, then goes away
        stand_in.bind(("127.0.0.1", port))
        stand_in.listen()
        proc = subprocess.Popen(
            procmem_cmd("run", "voting", "-e", f"tcp/127.0.0.1:{port}"),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        conn, _ = stand_in.accept()
        conn.close()
    try:
        yield proc, port
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(20)


def test_a_service_started_before_its_router_joins_it(
    voting_first: tuple[subprocess.Popen[bytes], int],
) -> None:
    proc, port = voting_first
    router = Router(port)
    try:
        assert healthy("voting", router.endpoint)
        assert proc.poll() is None
    finally:
        router.stop()


def test_a_service_outlives_a_router_restart(voting_first: tuple[subprocess.Popen[bytes], int]) -> None:
    proc, port = voting_first
    first = Router(port)
    assert healthy("voting", first.endpoint)
    first.proc.kill()
    first.proc.wait()
    second = Router(port)
    try:
        assert healthy("voting", second.endpoint)  # its token re-declared to the new router
        assert proc.poll() is None
    finally:
        second.stop()
