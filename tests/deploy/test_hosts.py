"""procmem on three hosts (network namespaces): camera, perception, memory, one router each.

The demo replayed on the camera host must learn and recognise exactly what it does on one host,
with the perception host's cable pulled for 5 s mid-run (lockstep loses nothing), and with the
perception host's router SIGKILLed mid-recording and started again (its clients reconnect, lockstep
plays the interrupted recording again); a live 30 fps camera loses frames while the cable is out and
recovers by itself once it is back.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import ROOT, free_port, procmem_cmd
from tests.deploy.hosts import PLACEMENT, Hosts, can_make_namespaces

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
MID_STREAM_FRAMES = 10
"""Frames of a recording segmentation has acknowledged when its router is killed."""
REWOUND = "again from its start"
"""What lockstep replay logs when it plays a file again after a restart."""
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


def demo_on_camera(
    hosts: Hosts, out: Path, fault: Callable[[], None] | None = None, after_learning: int = 2
) -> list[tuple[float, str]]:
    """``procmem demo -e`` on the camera host, its lines with when they came; ``fault`` runs once
    after ``after_learning`` demonstrations were learned, while the next one plays."""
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
        if fault is not None and learned == after_learning:
            fault()
            fault = None
    assert proc.wait(DEMO_TIMEOUT_S) == 0, "".join(line for _, line in lines[-20:])
    return lines


def test_the_demo_on_three_hosts_equals_one_host_through_a_5s_cable_cut(
    hosts: Hosts, tmp_path: Path, one_host: bytes
) -> None:
    hosts.pipeline(tmp_path / "memory.sqlite3", qos="deterministic")

    def cable_out() -> None:
        hosts.cut("perception")
        time.sleep(CUT_S)
        hosts.restore("perception")

    lines = demo_on_camera(hosts, tmp_path / "demo", cable_out)
    assert (tmp_path / "demo" / "result.json").read_bytes() == one_host
    learned = [t for t, line in lines if " learn " in line]
    assert learned[2] - learned[1] >= CUT_S  # the replay really waited for the cable


def test_a_router_killed_mid_stream_loses_no_procedure(hosts: Hosts, tmp_path: Path, one_host: bytes) -> None:
    """SIGKILL of the perception host's router while a recording plays, a new one started: its
    clients reconnect (the same processes), the lockstep replay plays the file again, and the demo
    ends as on one host."""
    hosts.pipeline(tmp_path / "memory.sqlite3", qos="deterministic")

    def kill_the_router() -> None:
        """Once segmentation has acknowledged MID_STREAM_FRAMES frames of a run that began after now."""
        acks = hosts.spawn("camera", "watch", "ack/segmentation", "--json", stdout=subprocess.PIPE)
        assert acks.stdout is not None
        first = None
        for line in acks.stdout:
            ack = _message(line)
            first = first or ack["stream"]
            if ack["stream"] != first and ack["frame_seq"] >= MID_STREAM_FRAMES:
                break
        acks.terminate()
        hosts.kill_router("perception")
        hosts.router("perception")

    lines = demo_on_camera(hosts, tmp_path / "demo", kill_the_router)
    assert (tmp_path / "demo" / "result.json").read_bytes() == one_host
    rewinds = [line.split(": ", 1)[-1].strip() for _, line in lines if REWOUND in line]
    assert rewinds, "the kill did not interrupt a recording"
    steps = [t for t, line in lines if " learn " in line or " recognise " in line]
    gaps = sorted(b - a for a, b in zip(steps, steps[1:], strict=False))
    print(
        f"router SIGKILL: {'; '.join(rewinds)}; longest gap between two recordings {gaps[-1]:.1f} s "
        f"(median {gaps[len(gaps) // 2]:.1f} s)"
    )
    assert all(hosts.services[name].poll() is None for name in PLACEMENT["perception"])  # reconnected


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
