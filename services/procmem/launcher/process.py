"""One supervised service process: spawn, prefixed output, restart with backoff, graceful stop."""

from __future__ import annotations

import collections
import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from typing import IO

from procmem.launcher.model import LaunchError, ServiceSpec

BACKOFF_FIRST_S = 0.2
BACKOFF_MAX_S = 10.0
STABLE_S = 10.0
"""A process that ran this long before failing starts its backoff afresh (as Docker does)."""
READER_JOIN_S = 1.0


class Output:
    """Serialises lines from all processes onto one stream, each prefixed ``name | ``."""

    def __init__(self, stream: IO[str] | None, width: int) -> None:
        self.stream = stream
        self.width = width
        self._lock = threading.Lock()

    def write(self, text: str) -> None:
        stream = self.stream or sys.stdout
        with self._lock:
            stream.write(text + "\n")
            stream.flush()

    def line(self, name: str, text: str) -> None:
        self.write(f"{name:<{self.width}} | {text}")


@dataclass(frozen=True)
class ProcessStatus:
    """What the launcher knows about one service."""

    name: str
    pid: int | None
    running: bool
    restarts: int
    exit_code: int | None
    """Of the last exit; 128 + N when killed by signal N (as Docker reports it)."""
    finished: bool
    """Exited and will not be restarted."""
    started_at: float | None
    """Wall-clock time (s) of the latest start."""


def _exit_code(returncode: int) -> int:
    return 128 - returncode if returncode < 0 else returncode


def resolve_argv(argv: tuple[str, ...]) -> list[str]:
    """``procmem ...`` runs with this interpreter, so services use the same install as the launcher."""
    return [sys.executable, "-m", "procmem", *argv[1:]] if argv and argv[0] == "procmem" else list(argv)


class ServiceProcess:
    """Runs ``spec`` and re-runs it as its restart policy says, until ``stopping`` is set."""

    def __init__(
        self, spec: ServiceSpec, base_env: dict[str, str], output: Output, stopping: threading.Event
    ) -> None:
        self.spec = spec
        self.env = {**base_env, "PYTHONUNBUFFERED": "1", **spec.environment}
        self.output = output
        self.stopping = stopping
        self.restarts = 0
        self.exit_code: int | None = None
        self.finished = False
        self.started_at: float | None = None
        self.tail: collections.deque[str] = collections.deque(maxlen=5)
        self._popen: subprocess.Popen[bytes] | None = None
        self._reader: threading.Thread | None = None
        self._lock = threading.Lock()
        self._watcher: threading.Thread | None = None
        self._started_mono = 0.0

    @property
    def pid(self) -> int | None:
        return self._popen.pid if self._popen is not None else None

    @property
    def running(self) -> bool:
        return self._popen is not None and self._popen.poll() is None

    def status(self) -> ProcessStatus:
        return ProcessStatus(
            self.spec.name,
            self.pid,
            self.running,
            self.restarts,
            self.exit_code,
            self.finished,
            self.started_at,
        )

    def start(self) -> None:
        """Spawn the process and supervise it from a thread of its own."""
        self._spawn()
        self._watcher = threading.Thread(target=self._supervise, name=f"up-{self.spec.name}", daemon=True)
        self._watcher.start()

    def _spawn(self) -> None:
        try:
            popen = subprocess.Popen(
                resolve_argv(self.spec.argv),
                cwd=self.spec.working_dir,
                env=self.env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # a terminal's Ctrl-C reaches the launcher only, which stops in order
            )
        except OSError as exc:
            raise LaunchError(f"{self.spec.name}: cannot run {self.spec.argv[0]}: {exc.strerror}") from None
        self._popen, self.started_at, self.exit_code = popen, time.time(), None
        self._started_mono = time.monotonic()
        self.output.write(f"{self.spec.name} started (pid {popen.pid})")
        self._reader = threading.Thread(target=self._pump, args=(popen,), daemon=True)
        self._reader.start()

    def _pump(self, popen: subprocess.Popen[bytes]) -> None:
        assert popen.stdout is not None
        for raw in popen.stdout:
            text = raw.decode(errors="replace").rstrip("\r\n")
            self.tail.append(text)
            self.output.line(self.spec.name, text)

    def _supervise(self) -> None:
        failures = 0
        while True:
            popen = self._popen
            assert popen is not None
            returncode = popen.wait()
            if self._reader is not None:
                self._reader.join(READER_JOIN_S)  # an orphaned grandchild may hold the pipe open
            ran_s = time.monotonic() - self._started_mono
            with self._lock:
                self.exit_code = _exit_code(returncode)
                if self.stopping.is_set() or not self.spec.restart.wants(self.exit_code, self.restarts):
                    self.finished = True
                    if not self.stopping.is_set():
                        self.output.write(f"{self.spec.name} exited with code {self.exit_code}")
                    return
            failures = 1 if ran_s >= STABLE_S else failures + 1
            delay = min(BACKOFF_FIRST_S * 2 ** (failures - 1), BACKOFF_MAX_S)
            self.output.write(
                f"{self.spec.name} exited with code {self.exit_code}; restart {self.restarts + 1} in {delay:.1f} s"
            )
            if self.stopping.wait(delay):
                with self._lock:
                    self.finished = True
                return
            with self._lock:
                if self.stopping.is_set():
                    self.finished = True
                    return
                self.restarts += 1
                try:
                    self._spawn()
                except LaunchError as exc:
                    self.tail.append(str(exc))
                    self.finished = True
                    return

    def kill(self, sig: signal.Signals = signal.SIGKILL) -> None:
        """Send ``sig`` to the process group (as a crash would; the supervisor then restarts it)."""
        popen = self._popen
        if popen is not None and popen.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(popen.pid, sig)

    def stop(self) -> None:
        """``stop_signal`` to the group, SIGKILL after ``stop_grace_period``; ``stopping`` must be set."""
        with self._lock:
            popen = self._popen
        if popen is not None and popen.poll() is None:
            self.kill(self.spec.stop_signal)
            try:
                popen.wait(self.spec.stop_grace_s)
            except subprocess.TimeoutExpired:
                self.output.write(
                    f"{self.spec.name} did not stop in {self.spec.stop_grace_s:g} s; killing it"
                )
                self.kill(signal.SIGKILL)
                popen.wait()
        if self._watcher is not None:
            self._watcher.join()
