"""``procmem view``'s bad input: a port in use (exit 1, a runtime failure) or out of range (exit 2), one line."""

from __future__ import annotations

import socket
import subprocess

import pytest

from tests.conftest import procmem_cmd

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds


def test_a_port_in_use_is_one_line() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        r = subprocess.run(
            procmem_cmd("view", "--port", str(port)), capture_output=True, text=True, timeout=60
        )
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.startswith(f"procmem: error: cannot serve Foxglove on 127.0.0.1:{port}: ")
    assert "Address already in use" in r.stderr and len(r.stderr.splitlines()) == 1


def test_a_port_out_of_range_is_one_line() -> None:
    r = subprocess.run(procmem_cmd("view", "--port", "70000"), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr == "procmem: error: invalid --port 70000: must be 0-65535\n"
