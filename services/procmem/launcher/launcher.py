"""Run a compose file's services as local processes: ordered, health-gated, supervised.

Example (what the demo does in-process)::

    from procmem import settings
    from procmem.launcher import Launcher

    with Launcher("compose.yaml", services=["memory"], env={**settings.environment(), "PROCMEM_PORT": "7450"}) as up:
        print(up.status()["memory"].pid)   # router, voting, ... memory are healthy here
    # every process is stopped here, in reverse start order
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO

from procmem import settings
from procmem.launcher.cameras import Camera, deployment
from procmem.launcher.health import AliveWatcher, check, port_open, tokens_on_bus
from procmem.launcher.model import LaunchError, Project
from procmem.launcher.process import Output, ProcessStatus, ServiceProcess
from procmem.wire import keys

POLL_S = 0.05
WATCH_TIMEOUT_MS = 2000
"""How long one attempt of the health watcher to open its session may take."""


class Launcher:
    """Start ``services`` (and their dependencies) from ``compose_path``; a context manager.

    ``env`` replaces this process's environment for interpolation and as the base of every process's
    environment. ``timeout_s`` bounds each wait for a dependency condition and for health.
    ``output`` receives the prefixed lines (default stdout); setting ``interrupt`` (a signal
    handler's event) abandons start-up and ``wait``. ``scale``: replicas per service (``--scale``);
    ``cameras``: one pipeline per camera, all through the one router (launcher/cameras.py).
    """

    def __init__(
        self,
        compose_path: str | Path = "compose.yaml",
        services: list[str] | None = None,
        env: Mapping[str, str] | None = None,
        *,
        timeout_s: float = 60.0,
        output: IO[str] | None = None,
        interrupt: threading.Event | None = None,
        scale: Mapping[str, int] | None = None,
        cameras: Sequence[Camera] = (),
    ) -> None:
        self.env = settings.environment() if env is None else dict(env)
        self.project: Project = deployment(compose_path, self.env, scale, cameras)
        self.names = self.project.selection(services)
        self.timeout_s = timeout_s
        self.output = Output(output, max(len(n) for n in self.names))
        self.stopping = threading.Event()
        self.interrupted = interrupt or threading.Event()
        """Set (e.g. by a signal handler) to abandon start-up and waits."""
        self.bus = settings.launcher_bus_config(self.project.connect, self.env, WATCH_TIMEOUT_MS)
        """How the launcher reaches the bus: the services' own config (a secured bus: as ``monitor``)."""
        self.watcher = AliveWatcher(self.bus)
        self.procs: dict[str, ServiceProcess] = {}
        self._healthy_pid: dict[str, int] = {}
        self._last_probe: dict[str, float] = {}
        self._reported_healthy: set[str] = set()

    def __enter__(self) -> Launcher:
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        """Start every selected service once its dependencies' conditions hold, then wait for health."""
        self._refuse_duplicates()
        for name in self.names:
            spec = self.project.services[name]
            for dep, condition in spec.depends_on.items():
                if dep in self.procs:
                    self._wait(dep, condition)
            if self.interrupted.is_set():
                return
            proc = ServiceProcess(spec, self.env, self.output, self.stopping)
            self.procs[name] = proc
            proc.start()
        for name in self.names:
            if self.project.services[name].healthcheck is not None:
                self._wait(name, "service_healthy")

    def _refuse_duplicates(self) -> None:
        """Fail if the bus already holds the tokens of services about to start: their health would lie."""
        connect = self.project.connect
        if not any(port_open(e) for e in connect):
            return
        held = tokens_on_bus(self.bus)
        clash = [
            name
            for name in self.names
            if (h := self.project.services[name].healthcheck) is not None
            and h.alive is not None
            and keys.alive_key(h.namespace, h.alive) in held
        ]
        if clash:
            raise LaunchError(
                f"already running on {', '.join(connect)}: {', '.join(clash)} (their liveliness tokens are "
                "held by other processes); stop them, or use another PROCMEM_PORT or PROCMEM_NAMESPACE"
            )

    def _wait(self, name: str, condition: str) -> None:
        """Block until ``name`` meets ``condition``; LaunchError if it cannot any more or times out."""
        proc = self.procs[name]
        deadline = time.monotonic() + self.timeout_s
        while not self.interrupted.is_set():
            if condition == "service_started":
                return
            if condition == "service_healthy" and self.healthy(name):
                if name not in self._reported_healthy:
                    self._reported_healthy.add(name)
                    self.output.write(f"{name} is healthy")
                return
            last = f": {proc.tail[-1].removeprefix('procmem: error: ')}" if proc.tail else ""
            if proc.finished:
                if condition == "service_completed_successfully" and proc.exit_code == 0:
                    return
                raise LaunchError(
                    f"{name} exited with code {proc.exit_code} (restarts {proc.restarts}){last}"
                )
            if time.monotonic() > deadline:
                want = "healthy" if condition == "service_healthy" else "completed"
                raise LaunchError(
                    f"{name} not {want} after {self.timeout_s:g} s (restarts {proc.restarts}){last}"
                )
            time.sleep(POLL_S)

    def healthy(self, name: str) -> bool:
        """Whether ``name`` runs and passes its healthcheck (no healthcheck: whether it runs)."""
        proc = self.procs.get(name)
        if proc is None or not proc.running:
            return False
        health = self.project.services[name].healthcheck
        if health is None:
            return True
        if health.alive is not None:
            return self.watcher.is_alive(health.namespace, health.alive)
        pid = proc.pid or 0
        if self._healthy_pid.get(name) == pid:  # command checks gate start-up only, as in compose
            return True
        now = time.monotonic()
        if now - self._last_probe.get(name, 0.0) < health.interval_s:
            return False
        self._last_probe[name] = now
        if check(health, self.watcher, proc.env, str(proc.spec.working_dir)):
            self._healthy_pid[name] = pid
            return True
        return False

    def status(self) -> dict[str, ProcessStatus]:
        """pid, restarts and last exit code of every started service, in start order."""
        return {name: proc.status() for name, proc in self.procs.items()}

    def wait(self, abort_on_exit: bool = False) -> int:
        """Block until ``interrupted``, every process finished, or (``abort_on_exit``) any finished.

        One-shot services that others wait for (``service_completed_successfully``) do not abort
        when they succeed. Returns 0 when interrupted, else the exit code of a finished process
        (the first non-zero one).
        """
        jobs = {
            dep
            for spec in self.project.services.values()
            for dep, condition in spec.depends_on.items()
            if condition == "service_completed_successfully"
        }
        while not self.interrupted.wait(POLL_S):
            finished = [p for p in self.procs.values() if p.finished]
            aborting = [p for p in finished if p.spec.name not in jobs or p.exit_code != 0]
            if (abort_on_exit and aborting) or len(finished) == len(self.procs):
                codes = [p.exit_code or 0 for p in finished]
                return next((c for c in codes if c != 0), 0)
        return 0

    def stop(self) -> None:
        """Stop services in reverse start order (stop_signal, then SIGKILL after the grace period)."""
        self.stopping.set()
        for name in reversed(list(self.procs)):
            self.procs[name].stop()
        self.watcher.close()
