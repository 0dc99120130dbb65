"""procmem on three hosts (network namespaces): camera, perception, memory, one router each.

The demo replayed on the camera host must learn and recognise exactly what it does on one host,
with the perception host's cable pulled for 5 s mid-run (lockstep loses nothing); a live 30 fps
camera loses frames while the cable is out and recovers by itself once it is back.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import ROOT, free_port, procmem_cmd
from tests.deploy.hosts import Hosts, can_make_namespaces

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(bool(can_make_namespaces()), reason=str(can_make_namespaces())),
]

CUT_S = 5.0
"""How long the perception host's cable is out (the fault, not a wait)."""
LIVE_FPS = "30"
LIVE_SOURCE = "mcap:recordings/train/water-flower-1.mcap"
DEMO_TIMEOUT_S = 600
RECOVERY_TIMEOUT_S = 60.0
STEADY_S = 3
"""Seconds of frames watched before the cut and after the recovery."""


@pytest.fixture
def hosts(tmp_path: Path) -> Iterator[Hosts]:
    h = Hosts(f"pm{os.getpid() % 100000}", tmp_path)
    try:
        yield h
    finally:
        h.close()


@pytest.fixture(scope="module")
def one_host(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """The demo's result.json from the usual single-host run (the reference)."""
    out = tmp_path_factory.mktemp("one-host")
    subprocess.run(
        procmem_cmd("demo", "--port", str(free_port()), "--out", str(out)),
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=DEMO_TIMEOUT_S,
    )
    return (out / "result.json").read_bytes()


def demo_on_camera(hosts: Hosts, out: Path, cut_after_learning: int | None = None) -> list[tuple[float, str]]:
    """``procmem demo -e`` on the camera host, its lines with when they came; optionally pull
    perception's cable after N demonstrations were learned."""
    proc = subprocess.Popen(
        hosts.command("camera", "demo", "-e", "tcp/127.0.0.1:7447", "--out", str(out)),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert proc.stdout is not None
    lines: list[tuple[float, str]] = []
    learned = 0
    for line in proc.stdout:
        lines.append((time.monotonic(), line))
        learned += " learn " in line
        if cut_after_learning is not None and learned == cut_after_learning:
            cut_after_learning = None
            hosts.cut("perception")
            time.sleep(CUT_S)
            hosts.restore("perception")
    assert proc.wait(DEMO_TIMEOUT_S) == 0, "".join(line for _, line in lines[-20:])
    return lines


def test_the_demo_on_three_hosts_equals_one_host_through_a_5s_cable_cut(
    hosts: Hosts, tmp_path: Path, one_host: bytes
) -> None:
    hosts.pipeline(tmp_path / "memory.sqlite3", qos="deterministic")
    lines = demo_on_camera(hosts, tmp_path / "demo", cut_after_learning=2)
    assert (tmp_path / "demo" / "result.json").read_bytes() == one_host
    learned = [t for t, line in lines if " learn " in line]
    assert learned[2] - learned[1] >= CUT_S  # the replay really waited for the cable


def _message(line: str) -> dict[str, Any]:
    """The message of one ``procmem watch --json`` line."""
    return dict(json.loads(line)["message"])


def _missing(seqs: list[int]) -> int:
    return max(seqs) - min(seqs) + 1 - len(set(seqs)) if seqs else 0


def test_a_live_camera_recovers_from_a_5s_cable_cut(hosts: Hosts, tmp_path: Path) -> None:
    hosts.pipeline(tmp_path / "memory.sqlite3", qos="live")
    watch = hosts.spawn("memory", "watch", "observation", "--json", stdout=subprocess.PIPE)
    assert watch.stdout is not None
    capture = hosts.spawn("camera", "run", "capture", "--source", LIVE_SOURCE, "--fps", LIVE_FPS, "--loop")
    frames = int(LIVE_FPS) * STEADY_S
    before = [_message(next(watch.stdout)) for _ in range(frames)]  # flowing camera -> perception -> memory
    cut_ns = time.time_ns()  # capture stamps frames with this clock
    hosts.cut("perception")
    time.sleep(CUT_S)
    hosts.restore("perception")
    restored_ns = time.time_ns()
    outage = []
    while (elapsed_s := (time.time_ns() - restored_ns) / 1e9) < RECOVERY_TIMEOUT_S:
        outage.append(_message(next(watch.stdout)))
        if outage[-1]["stamp_ns"] > restored_ns:  # a frame captured after the cable came back
            break
    assert outage and outage[-1]["stamp_ns"] > restored_ns, f"no new frame within {RECOVERY_TIMEOUT_S:g} s"
    after = [outage.pop()] + [_message(next(watch.stdout)) for _ in range(frames - 1)]
    assert capture.poll() is None
    seqs = [m["seq"] for m in before + outage + after]
    during = [m["seq"] for m in before[-1:] + outage + after[:1]]
    print(
        f"live {LIVE_FPS} fps, cable out {CUT_S:g} s: frames lost {_missing([m['seq'] for m in before])} in the "
        f"{STEADY_S} s before, {_missing(during)} from the cut until a new frame arrived {elapsed_s:.2f} s after "
        f"the restore ({sum(m['stamp_ns'] < cut_ns for m in outage)} older ones delivered late), "
        f"{_missing([m['seq'] for m in after])} in the {STEADY_S} s after; {_missing(seqs)} of "
        f"{max(seqs) - min(seqs) + 1} in all"
    )
