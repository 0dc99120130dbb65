"""Lossless means checked (issue 13, failure 1): the README's recipe, ``procmem up segmentation``
(compose.yaml's live QoS) then ``procmem replay recordings/train/*.mcap --lockstep``, once let
segmentation drop 459 of 840 frames while the replay reported success, and memory stored
pour-bottle as ``[move, put_down]``. Now a lockstep stream is lossless in every service whatever its
QoS, every service reports its drops in its acks, and the memory learns what one process learns.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from procmem.bus import Bus, BusConfig
from procmem.wire import keys, messages
from tests.conftest import ROOT, free_port, procmem_cmd
from tests.e2e.test_pipeline_bus import in_process_outputs

TRAIN = sorted(f"train/{p.name}" for p in (ROOT / "recordings" / "train").glob("*.mcap"))


def up(env: dict[str, str], *services: str) -> subprocess.Popen[str]:
    """``procmem up SERVICES`` as a user runs it; returns once it says everything is running."""
    proc = subprocess.Popen(
        procmem_cmd("up", *services),
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("up: "):
            return proc
    raise AssertionError(f"procmem up exited with {proc.wait()}")


@pytest.mark.slow
def test_the_readme_recipe_under_live_qos_learns_what_one_process_learns(tmp_path: Path) -> None:
    port = free_port()
    env = {
        **os.environ,
        "PROCMEM_PORT": str(port),
        "PROCMEM_DB": str(tmp_path / "memory.sqlite3"),
        "PROCMEM_LOG": "warning",
    }
    env.pop("PROCMEM_QOS", None)  # compose.yaml's default: live
    services = up(env, "segmentation")
    try:
        files = [str(ROOT / "recordings" / name) for name in TRAIN]
        done = subprocess.run(
            procmem_cmd(
                "replay", *files, "--lockstep", "--window", "8", "--keys", "frame", "--keys", "demo/control"
            ),
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stderr
        with Bus(BusConfig(connect=(f"tcp/127.0.0.1:{port}",)), "test") as bus:
            (stored,) = bus.query(keys.memory_key("default", "procedures"))
            acks = bus.query(keys.ack_key("default", "*"))
    finally:
        services.terminate()
        services.wait(60)
    learned = {m.name: m.sequence for m in in_process_outputs(TRAIN)["procedure/learned"]}
    assert isinstance(stored, messages.ProcedureList)
    assert {p.name: p.sequence for p in stored.procedures} == learned
    assert {a.service for a in acks} == {"segmentation", "recognition", "voting", "memory"}
    assert all(a.qos == "live" and a.dropped == {} for a in acks), acks
