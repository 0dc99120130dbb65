"""Three hosts on one machine (``scripts/netns-hosts``) running procmem as docs/deploy.md, "Several hosts" does."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from tests.conftest import ROOT

SCRIPT = ROOT / "scripts" / "netns-hosts"
ADDRESS = {"camera": "10.77.15.1", "perception": "10.77.15.2", "memory": "10.77.15.3"}
"""What scripts/netns-hosts gives each host."""
PORT = 7447
"""Inside the namespaces (each host has its own network stack; the machine's 7447 is untouched)."""
PLACEMENT = {"perception": ("segmentation", "recognition"), "memory": ("memory", "voting")}
"""Consumers first on each host, as compose.yaml orders them; capture (or a replay) runs on camera."""


def can_make_namespaces() -> str | None:
    """None if ``ip netns`` works here, else why not (the tests skip with it)."""
    if os.geteuid() != 0:
        return "ip netns needs root"
    probe = f"pmprobe{os.getpid()}"
    done = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if done.returncode != 0:
        return f"ip netns add is not permitted here: {done.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], check=True)
    return None


class Hosts:
    """The three namespaces, a router on each (linked to the other two) and the processes started."""

    def __init__(self, prefix: str, log_dir: Path) -> None:
        self.prefix, self.log_dir = prefix, log_dir
        self.procs: list[subprocess.Popen[str]] = []
        self.routers: dict[str, subprocess.Popen[str]] = {}
        self.services: dict[str, subprocess.Popen[str]] = {}
        subprocess.run([str(SCRIPT), "up", prefix], check=True, capture_output=True)

    def namespace(self, host: str) -> str:
        return f"{self.prefix}-{host}"

    def command(self, host: str, *args: str) -> list[str]:
        """``ip netns exec <host> procmem ARGS`` with this interpreter."""
        return ["ip", "netns", "exec", self.namespace(host), sys.executable, "-m", "procmem", *args]

    def spawn(
        self, host: str, *args: str, env: dict[str, str] | None = None, stdout: int | None = None
    ) -> subprocess.Popen[str]:
        """Start ``procmem ARGS`` on ``host``; its log goes to ``<log_dir>/<host>-<args>.log`` (appended:
        a process started again writes after the one before)."""
        name = "-".join(args[:2]).replace("/", "-")
        with open(self.log_dir / f"{host}-{name}.log", "a") as log:
            proc = subprocess.Popen(
                self.command(host, *args),
                stdout=log if stdout is None else stdout,
                stderr=log,
                env={**os.environ, **(env or {})},
                cwd=ROOT,
                text=True,
            )
        self.procs.append(proc)
        return proc

    def router(self, host: str) -> subprocess.Popen[str]:
        others = [arg for h, a in ADDRESS.items() if h != host for arg in ("-e", f"tcp/{a}:{PORT}")]
        self.routers[host] = self.spawn(host, "run", "router", "-l", f"tcp/0.0.0.0:{PORT}", *others)
        return self.routers[host]

    def kill_router(self, host: str) -> None:
        """SIGKILL ``host``'s router, as a crash would."""
        self.routers[host].kill()
        self.routers[host].wait()

    def pipeline(self, db: Path, qos: str) -> None:
        """Routers on the three hosts, then the four services in PLACEMENT order."""
        env = {"PROCMEM_QOS": qos, "PROCMEM_LOG": "warning"}
        for host in ADDRESS:
            self.router(host)
        for host, services in PLACEMENT.items():
            for service in services:
                extra = ("--db", str(db)) if service == "memory" else ()
                self.services[service] = self.spawn(host, "run", service, *extra, env=env)
        for services in PLACEMENT.values():
            for service in services:
                self.check_health("camera", service)

    def check_health(self, host: str, service: str, timeout_s: float = 60.0) -> None:
        done = subprocess.run(
            self.command(host, "health", service, "--timeout", f"{timeout_s:g}"),
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, f"{service} seen from {host}: {done.stdout}{done.stderr}"

    def cut(self, host: str) -> None:
        subprocess.run([str(SCRIPT), "cut", host, self.prefix], check=True)

    def restore(self, host: str) -> None:
        subprocess.run([str(SCRIPT), "restore", host, self.prefix], check=True)

    def close(self) -> None:
        """SIGTERM everything started here (then SIGKILL), and remove the namespaces."""
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in reversed(self.procs):
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        subprocess.run([str(SCRIPT), "down", self.prefix], check=True)
