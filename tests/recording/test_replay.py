"""Free-running replay: recorded timing, windows, filters, namespaces, remaps, loops, bad files."""

from __future__ import annotations

import os
import subprocess
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from procmem.bus import Bus, BusConfig, wait_for
from procmem.errors import ConfigError, RecordingError
from procmem.recording.replay import KeyMap, ReplayOptions, parse_remap, replay
from procmem.wire import messages as m
from tests.clock import FakeClock
from tests.conftest import Router, procmem_cmd
from tests.recording.pipeline import T0, Echo, demo_messages, served, write_recording

STEP_NS = 100_000_000


@contextmanager
def sink(cfg: BusConfig, expr: str) -> Iterator[list[tuple[str, int, float]]]:
    """(key, seq, receive time) of everything on ``expr``, through one subscription (in order)."""
    from procmem.wire import codec

    got: list[tuple[str, int, float]] = []
    lock = threading.Lock()
    with Bus(cfg, "sink") as bus:
        session = bus.session
        assert session is not None

        def listener(s) -> None:  # type: ignore[no-untyped-def]
            msg = codec.decode(s.payload.to_bytes(), str(s.encoding))
            with lock:
                got.append((str(s.key_expr), msg.seq, time.monotonic()))

        session.declare_subscriber(expr, listener)
        yield got


def marks(n: int) -> list:
    key = "procmem/default/demo/control"
    return [
        (
            key,
            m.DemoControl(seq=i, stamp_ns=T0 + i * STEP_NS, command="reset", task="t", frame_seq=-1),
            T0 + i * STEP_NS,
        )
        for i in range(n)
    ]


@pytest.mark.parametrize("rate", [1.0, 4.0])
@pytest.mark.slow
def test_rate_keeps_the_recorded_timing(tmp_path: Path, bus_cfg: BusConfig, rate: float) -> None:
    path = write_recording(tmp_path / "a.mcap", marks(11))
    clock = FakeClock()
    start = clock.monotonic_ns()
    with sink(bus_cfg, "procmem/test/**") as got, Bus(bus_cfg, "replay") as bus:
        stats = replay(bus, [path], ReplayOptions(rate=rate), clock=clock)
        assert wait_for(lambda: len(got) == 11, 5.0)
    # each message after the first is published when its recorded offset, divided by the rate, is due
    assert clock.wakes == [start + round(i * STEP_NS / rate) for i in range(1, 11)]
    assert stats.seconds == 10 * STEP_NS / rate / 1e9


@pytest.mark.slow
def test_start_end_keys_namespace_and_remap(tmp_path: Path, bus_cfg: BusConfig) -> None:
    items = demo_messages(30)  # frames every 10 ms from T0 + 10 ms, marks at T0
    path = write_recording(tmp_path / "a.mcap", items)
    options = ReplayOptions(
        rate=0, start_s=0.05, end_s=0.1, keys=("frame",), remap=(("frame", "cam2/frame"),)
    )
    with sink(bus_cfg, "procmem/**") as got, Bus(bus_cfg, "replay") as bus:
        stats = replay(bus, [path], options)
        assert wait_for(lambda: len(got) == 6, 5.0)
    # recorded procmem/default/frame -> procmem/test/frame (namespace) -> procmem/test/cam2/frame (remap)
    assert [(k, s) for k, s, _ in got] == [("procmem/test/cam2/frame", s) for s in range(4, 10)]
    assert stats.messages == 6 and stats.per_key == {"procmem/test/cam2/frame": 6}


def test_key_map_rules() -> None:
    km = KeyMap(
        "lab", [parse_remap("frame=camera2/frame"), parse_remap("procmem/lab/truth=procmem/eval/truth")]
    )
    assert km("procmem/default/frame") == "procmem/lab/camera2/frame"
    assert km("procmem/default/truth") == "procmem/eval/truth"
    assert km("procmem/x/demo/control") == "procmem/lab/demo/control"
    assert km("procmem/x/framex") == "procmem/lab/framex"  # prefixes match whole chunks only
    assert km("other/key") == "other/key"
    with pytest.raises(ConfigError):
        parse_remap("frame")


@pytest.mark.slow
def test_loop_replays_again_until_stopped(tmp_path: Path, bus_cfg: BusConfig) -> None:
    path = write_recording(tmp_path / "a.mcap", marks(5))
    stop = threading.Event()
    with sink(bus_cfg, "procmem/test/**") as got, Bus(bus_cfg, "replay") as bus:
        result: list = []
        thread = threading.Thread(
            target=lambda: result.append(replay(bus, [path], ReplayOptions(rate=0, loop=True), stop))
        )
        thread.start()
        assert wait_for(lambda: len(got) >= 12, 10.0)
        stop.set()
        thread.join(10)
    assert result[0].passes >= 2
    assert [s for _, s, _ in got[:10]] == [0, 1, 2, 3, 4] * 2


def test_truncated_files_need_allow_truncated(tmp_path: Path, bus_cfg: BusConfig) -> None:
    path = write_recording(tmp_path / "a.mcap", marks(200), chunk_size=1000)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with Bus(bus_cfg, "replay") as bus:
        with pytest.raises(RecordingError, match="truncated .* --allow-truncated"):
            replay(bus, [cut], ReplayOptions(rate=0))
        stats = replay(bus, [cut], ReplayOptions(rate=0, allow_truncated=True))
    assert 0 < stats.messages < 200


@pytest.mark.slow
def test_cli_lockstep_replay(router: Router, tmp_path: Path, bus_cfg: BusConfig) -> None:
    items = demo_messages(20)
    path = write_recording(tmp_path / "a.mcap", items)
    echo = Echo()
    with served(echo, bus_cfg):
        cmd = procmem_cmd(
            "replay",
            str(path),
            "--lockstep",
            "--window",
            "2",
            "--ack-from",
            "echo",
            "-e",
            router.endpoint,
            "-n",
            "test",
        )
        done = subprocess.run(
            cmd, capture_output=True, text=True, timeout=60, env={**os.environ, "PROCMEM_LOG": "warning"}
        )
    assert done.returncode == 0, done.stderr
    assert "lockstep on echo (W=2)" in done.stdout
    assert echo.received == [(k.split("/", 2)[2], msg.seq) for k, msg, _ in items]
