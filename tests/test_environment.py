"""One environment (issue 13, failure 7): ``PROCMEM_PORT`` used to move only ``procmem up``, while
every other command and the example apps stayed on 7447. Now ``$PROCMEM_CONNECT`` (an endpoint) and
``$PROCMEM_PORT`` (the router's port on 127.0.0.1) are honoured by every command and both examples,
in that order after an explicit ``-e``."""

from __future__ import annotations

import contextlib
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest

from procmem.bus import Bus, BusConfig
from procmem.wire import keys
from tests.conftest import ROOT, free_port, procmem_cmd, wait_port
from tests.services.test_memory import execution


@pytest.mark.slow
def test_procmem_port_and_connect_reach_every_command_and_the_examples(tmp_path: Path) -> None:
    port = free_port()
    env = {**os.environ, "PROCMEM_PORT": str(port), "PROCMEM_LOG": "warning"}
    env.pop("PROCMEM_CONNECT", None)
    procs: list[subprocess.Popen[Any]] = [
        subprocess.Popen(procmem_cmd("run", "router"), env=env, stderr=subprocess.DEVNULL)
    ]
    try:
        wait_port(port)
        procs.append(subprocess.Popen(procmem_cmd("run", "memory", "--db", str(tmp_path / "m.db")), env=env))
        health = subprocess.run(
            procmem_cmd("health", "memory", "--timeout", "30"), env=env, capture_output=True, text=True
        )
        assert health.returncode == 0, health.stderr
        watch = subprocess.Popen(
            procmem_cmd("watch", "task/recognized", "--count", "1"),
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        app = subprocess.Popen(
            [sys.executable, str(ROOT / "examples" / "subscribe_task.py")],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        procs += [watch, app]
        printed: queue.Queue[str] = queue.Queue()
        stdout = app.stdout
        assert stdout is not None
        threading.Thread(target=lambda: list(map(printed.put, stdout)), daemon=True).start()
        # publish until both have seen a recognition: neither says when its subscription is in place
        with Bus(BusConfig(connect=(f"tcp/127.0.0.1:{port}",)), "test") as bus:
            for seq in range(600):
                if watch.poll() is not None and not printed.empty():
                    break
                bus.publish(keys.EXECUTION, execution(seq, ("bottle", "grasp")))
                with contextlib.suppress(subprocess.TimeoutExpired):
                    watch.wait(0.1)
        assert watch.returncode == 0 and watch.stdout is not None
        assert "TaskRecognition/" in watch.stdout.read()
        assert printed.get(timeout=1).startswith("None")  # nothing learned: no name, as the example prints
        for variables in ({"PROCMEM_PORT": str(port)}, {"PROCMEM_CONNECT": f"tcp/127.0.0.1:{port}"}):
            base = {k: v for k, v in env.items() if k not in ("PROCMEM_PORT", "PROCMEM_CONNECT")}
            query = subprocess.run(
                [sys.executable, str(ROOT / "examples" / "query_memory.py")],
                env={**base, **variables},
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert query.returncode == 0 and query.stdout.startswith("None then []"), (variables, query)
    finally:
        for proc in reversed(procs):
            proc.terminate()
            proc.wait(30)
