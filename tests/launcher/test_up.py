"""``procmem up`` over real processes and a real Zenoh router on a free loopback port.

The fixture project (tests/fixtures/launcher/compose.yaml): router <- alpha <- beta <- gamma,
each gated on the previous one's health (liveliness tokens; gamma's own check is a shell
command), alpha also on a one-shot ``setup`` completing, and beta crashing on its first run.
"""

from __future__ import annotations

import io
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from procmem.bus import BusConfig, wait_for
from procmem.launcher import Launcher, LaunchError
from procmem.launcher.health import tokens_on_bus
from tests.conftest import FIXTURES, Router, free_port, procmem_cmd

PROJECT = FIXTURES / "launcher" / "compose.yaml"
HOLDERS = ("alpha", "beta", "gamma")


@pytest.fixture
def project_env(tmp_path: Path) -> dict[str, str]:
    return {**os.environ, "TEST_PORT": str(free_port()), "PYTHON": sys.executable, "STATE": str(tmp_path)}


def index(lines: list[str], text: str) -> int:
    """The index of the first line containing ``text``."""
    return next(i for i, line in enumerate(lines) if text in line)


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def assert_dependency_order(lines: list[str]) -> None:
    assert index(lines, "setup exited with code 0") < index(lines, "alpha started (pid")
    assert index(lines, "router is healthy") < index(lines, "alpha started (pid")
    assert index(lines, "alpha alive") < index(lines, "alpha is healthy") < index(lines, "beta started (pid")
    # beta crashes once (exit 3) before it holds its token; gamma waits for the second run.
    assert index(lines, "beta exited with code 3; restart 1") < index(lines, "beta alive")
    assert index(lines, "beta alive") < index(lines, "gamma started (pid")


@pytest.mark.slow
def test_launcher_gates_on_health_restarts_a_killed_service_and_stops_in_reverse(
    project_env: dict[str, str],
) -> None:
    out = io.StringIO()
    with Launcher(PROJECT, env=project_env, timeout_s=30, output=out) as up:
        status = up.status()
        assert list(status) == ["router", "setup", "alpha", "beta", "gamma"]
        assert all(status[n].running for n in ("router", *HOLDERS))
        assert status["setup"].finished and status["setup"].exit_code == 0
        assert status["beta"].restarts == 1
        starts = [status[n].started_at or 0.0 for n in ("router", *HOLDERS)]
        assert starts == sorted(starts)
        assert_dependency_order(out.getvalue().splitlines())

        old = status["alpha"].pid
        assert old is not None
        os.kill(old, signal.SIGKILL)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            alpha = up.status()["alpha"]
            if alpha.pid != old and alpha.running and up.healthy("alpha"):
                break
            time.sleep(0.05)
        alpha = up.status()["alpha"]
        assert alpha.pid != old and up.healthy("alpha")
        assert (alpha.restarts, up.status()["beta"].restarts, up.status()["router"].restarts) == (1, 1, 0)
        assert "alpha exited with code 137; restart 1" in out.getvalue()
        pids = [s.pid for s in up.status().values()]
    lines = out.getvalue().splitlines()
    assert all(pid is not None and gone(pid) for pid in pids)
    stopping = [line.split("|")[1].split()[0] for line in lines if line.endswith("stopping")]
    assert stopping == ["gamma", "beta", "alpha"]


def read_until(
    proc: subprocess.Popen[str], lines: list[str], text: str, timeout_s: float
) -> threading.Thread:
    """Collect ``proc``'s stdout lines into ``lines`` until one contains ``text``; the returned
    reader thread goes on collecting until the output ends."""
    found: queue.Queue[bool] = queue.Queue()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line.rstrip("\n"))
            if text in line:
                found.put(True)
        found.put(False)

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    assert found.get(timeout=timeout_s), f"{text!r} never appeared:\n" + "\n".join(lines)
    return reader


@pytest.mark.slow
def test_up_command_starts_in_order_and_sigterm_stops_everything(project_env: dict[str, str]) -> None:
    proc = subprocess.Popen(
        procmem_cmd("up", "-f", str(PROJECT), "--timeout", "30"),
        env=project_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: list[str] = []
    try:
        reader = read_until(proc, lines, "running; Ctrl-C stops them", timeout_s=60)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(10)  # its output has ended: every line is in
    assert_dependency_order(lines)
    started = [re.search(r"^(\w+) started \(pid (\d+)\)$", line) for line in lines]
    pids = {m[1]: int(m[2]) for m in started if m}
    assert list(pids) == ["router", "setup", "alpha", "beta", "gamma"]
    assert all(gone(pid) for pid in pids.values())
    stopping = [line.split("|")[1].split()[0] for line in lines if line.endswith("stopping")]
    assert stopping == ["gamma", "beta", "alpha"]


@pytest.mark.slow
def test_port_in_use_is_one_clear_line(project_env: dict[str, str], router: Router) -> None:
    env = {**project_env, "TEST_PORT": str(router.port)}
    done = subprocess.run(
        procmem_cmd("up", "-f", str(PROJECT)), env=env, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 1
    errors = done.stderr.strip().splitlines()
    assert len(errors) == 1, done.stderr
    assert errors[0].startswith("procmem: error: router exited with code 1")
    assert "cannot listen on tcp/127.0.0.1" in errors[0] and "Address already in use" in errors[0]
    assert "alpha started" not in done.stdout


def test_services_already_on_the_bus_are_refused(project_env: dict[str, str], router: Router) -> None:
    """A router of the same namespace on the port would make our failing router look healthy."""
    env = {**project_env, "TEST_PORT": str(router.port), "TEST_NAMESPACE": "default"}
    # zenoh.open in router mode listens ~0.5 s (scouting delay) before the router declares its token.
    assert wait_for(
        lambda: "procmem/default/alive/router" in tokens_on_bus(BusConfig(connect=(router.endpoint,))), 10
    )
    up = Launcher(PROJECT, env=env, output=io.StringIO())
    with pytest.raises(LaunchError, match=r"already running on tcp/127.0.0.1:\d+: router \("), up:
        pass
    assert up.status() == {}


@pytest.mark.slow
def test_api_raises_launch_error_and_leaves_nothing_running(
    project_env: dict[str, str], router: Router
) -> None:
    up = Launcher(
        PROJECT, ["alpha"], env={**project_env, "TEST_PORT": str(router.port)}, output=io.StringIO()
    )
    with pytest.raises(LaunchError, match="router exited with code 1"), up:
        pass
    assert all(s.finished and not s.running for s in up.status().values())
    assert list(up.status()) == ["router", "setup"]


@pytest.mark.slow
def test_abort_on_exit_and_stop_grace_period(tmp_path: Path) -> None:
    compose = tmp_path / "compose.yaml"
    compose.write_text(
        """
services:
  stubborn:
    command: ["/bin/sh", "-c", "trap '' TERM; echo ready; while true; do sleep 0.1; done"]
    stop_grace_period: 300ms
  init:
    command: ["/bin/sh", "-c", "echo init done"]
  quitter:
    command: ["/bin/sh", "-c", "sleep 0.3; echo bye; exit 5"]
    depends_on:
      stubborn: {condition: service_started}
      init: {condition: service_completed_successfully}
"""
    )
    done = subprocess.run(
        procmem_cmd("up", "-f", str(compose), "--abort-on-exit"), capture_output=True, text=True, timeout=30
    )
    assert done.returncode == 5, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert "stubborn | ready" in lines and "quitter  | bye" in lines  # a finished init job does not abort
    assert index(lines, "init exited with code 0") < index(lines, "quitter started")
    assert index(lines, "quitter exited with code 5") < index(
        lines, "stubborn did not stop in 0.3 s; killing it"
    )


@pytest.mark.slow
def test_health_command(router: Router) -> None:
    def health(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            procmem_cmd("health", *args), capture_output=True, text=True, timeout=30, env=os.environ
        )

    ok = health("router", "-e", router.endpoint)
    assert ok.returncode == 0 and ok.stdout.strip() == "router: healthy (procmem/default/alive/router seen)"
    missing = health("capture", "-e", router.endpoint, "--timeout", "0.5")
    assert missing.returncode == 1 and len(missing.stdout.splitlines()) == 1
    assert "unhealthy" in missing.stdout
    other_ns = health("router", "-e", router.endpoint, "--namespace", "elsewhere", "--timeout", "0.5")
    assert other_ns.returncode == 1
    nobody = health("router", "-e", f"tcp/127.0.0.1:{free_port()}", "--timeout", "0.5")
    assert nobody.returncode == 1 and len(nobody.stdout.splitlines()) == 1 and not nobody.stderr
