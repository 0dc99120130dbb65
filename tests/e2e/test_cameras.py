"""Several cameras through one router (``procmem up --camera NS=SOURCE``): each camera's pipeline
runs in its own namespace, two streams at once give each camera exactly the outputs of one
pipeline in one process, each camera learns into its own memory, and the README's recipe (two
live simulated cameras) runs as written."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from procmem.bus import Bus
from procmem.launcher import Camera
from procmem.persistence.store import MemoryStore
from procmem.wire import codec, keys
from tests.conftest import ROOT, free_port
from tests.e2e.conftest import launched
from tests.e2e.test_pipeline_bus import FILES, OUTPUTS, bus_outputs, in_process_outputs

pytestmark = pytest.mark.slow  # every test here starts processes

STREAMS = {"left": FILES, "right": ["train/sort-toys-1.mcap", "cue/sort-toys-cue2.mcap"]}
"""What each camera plays: different tasks, so a message in the wrong namespace would show."""
README = (ROOT / "README.md").read_text()
RECIPE_MARK = "**Several cameras.**"
WATCHED = 10
"""Executions the README's watch line waits for (both cameras produce them at once)."""


def test_two_cameras_at_once_each_give_the_outputs_of_one_pipeline(tmp_path: Path) -> None:
    expected = {ns: in_process_outputs(files) for ns, files in STREAMS.items()}
    with launched(tmp_path, cameras=[Camera(ns) for ns in STREAMS]) as pipeline:
        assert {n for n in pipeline.launcher.status() if n.startswith("right/")} == {
            f"right/{s}" for s in keys.SERVICES
        }
        with ThreadPoolExecutor(len(STREAMS)) as pool:
            runs = {
                ns: pool.submit(
                    bus_outputs,
                    dataclasses.replace(pipeline, cfg=dataclasses.replace(pipeline.cfg, namespace=ns)),
                    files,
                    8,
                )
                for ns, files in STREAMS.items()
            }
            got = {ns: run.result() for ns, run in runs.items()}
        alive = {}
        for ns in STREAMS:
            with Bus(dataclasses.replace(pipeline.cfg, namespace=ns), "test") as bus:
                alive[ns] = bus.alive_services()
    for ns in STREAMS:
        for key in OUTPUTS:
            assert [codec.decode(m) for m in got[ns][key]] == expected[ns][key], (ns, key)
            assert got[ns][key] == [codec.encode(m)[0] for m in expected[ns][key]], (ns, key)
        (learned,) = expected[ns]["procedure/learned"]
        store = MemoryStore(tmp_path / f"memory-{ns}.sqlite3")
        assert [p.name for p in store.procedures()] == [learned.name]  # each camera its own memory
        store.close()
        assert set(keys.SERVICES) <= alive[ns]


def recipe() -> list[str]:
    """The command lines of the README's several-cameras block."""
    start = README.index("```sh", README.index(RECIPE_MARK)) + len("```sh")
    return [line for line in README[start : README.index("```", start)].splitlines() if line.strip()]


def test_the_readme_recipe_runs_two_live_cameras_as_written(tmp_path: Path) -> None:
    up, watch = recipe()
    assert up.endswith(" &") and watch.endswith(f"--count {WATCHED}")
    for name in ("recordings", "compose.yaml"):
        (tmp_path / name).symlink_to(ROOT / name)
    port = str(free_port())
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
        "PROCMEM_PORT": port,
        "PROCMEM_LOG": "warning",
        "PROCMEM_DB": str(tmp_path / "memory.sqlite3"),  # not next to compose.yaml (the repository)
    }
    for name in ("PROCMEM_CONNECT", "PROCMEM_NAMESPACE", "PROCMEM_QOS"):
        env.pop(name, None)
    services = subprocess.Popen(
        f"exec {up.removesuffix(' &')}",  # the shell becomes procmem up, which Ctrl-C stops
        shell=True,
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        done = subprocess.run(
            watch, shell=True, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
        )
    finally:
        os.killpg(services.pid, signal.SIGINT)
        stopped = services.wait(60)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == WATCHED
    assert {line.split()[0] for line in lines} == {"procmem/left/execution", "procmem/right/execution"}
    assert stopped == 0
    assert {p.name for p in tmp_path.glob("memory-*.sqlite3")} == {
        "memory-left.sqlite3",
        "memory-right.sqlite3",
    }
