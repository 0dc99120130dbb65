"""The capture service: pacing and drop counting in process, then the real process over Zenoh."""

from __future__ import annotations

import contextlib
import importlib.util
import itertools
import os
import re
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from procmem.adapters.frames import frame_arrays, make_frame
from procmem.bus import Bus, BusConfig, Inbox, serve, wait_for
from procmem.errors import ConfigError
from procmem.recording.writer import RecordingWriter
from procmem.services import capture
from procmem.services.sources import Item, McapSource, SimSource, open_source
from procmem.wire import codec, keys
from procmem.wire.messages import DemoControl, Frame
from tests.clock import FakeClock
from tests.conftest import FIXTURES, Router, procmem_cmd

T0 = 1_700_000_000_000_000_000
ENV = {**os.environ, "PROCMEM_LOG": "info"}


@contextlib.contextmanager
def capture_process(router: Router, *args: str) -> Iterator[subprocess.Popen[str]]:
    """A ``procmem run capture`` process on the test router; killed if the test leaves it running."""
    proc = subprocess.Popen(
        procmem_cmd("run", "capture", *args, "-e", router.endpoint, "-n", "test"),
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def sigterm(proc: subprocess.Popen[str]) -> str:
    """Stop ``proc`` as a launcher would; returns its stderr."""
    proc.send_signal(signal.SIGTERM)
    return proc.communicate(timeout=5)[1]


def tiny_frame(i: int, stamp_ns: int = 0) -> Frame:
    """A 32x24 frame whose colour bytes all equal ``i`` (so order survives renumbering)."""
    return make_frame(
        seq=100 + i,
        stamp_ns=stamp_ns,
        bgr=np.full((24, 32, 3), i, np.uint8),
        depth=np.full((24, 32), 1000, np.uint16),
        depth_scale=1000.0,
        fx=30.0,
        fy=30.0,
        cx=15.5,
        cy=11.5,
    )


def write_demo(path: Path, frames: int, fps: float) -> Path:
    """A demonstration recording: start(-1), ``frames`` frames at ``fps``, end(last frame)."""
    period = int(1e9 / fps)
    with RecordingWriter(path) as w:
        start = DemoControl(seq=0, stamp_ns=T0, command="start", task="pour-bottle", frame_seq=-1)
        w.write_message(keys.DEMO_CONTROL.key("default"), start, log_time_ns=T0)
        for i in range(frames):
            stamp = T0 + i * period
            w.write_message(keys.FRAME.key("default"), tiny_frame(i, stamp), log_time_ns=stamp)
        last = T0 + (frames - 1) * period
        end = DemoControl(seq=1, stamp_ns=last, command="end", task="pour-bottle", frame_seq=100 + frames - 1)
        w.write_message(keys.DEMO_CONTROL.key("default"), end, log_time_ns=last + 1)
    return path


def received(inbox: Inbox) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    while (item := inbox.get(timeout=0.3)) is not None:
        key, payload, encoding = item
        out.setdefault(key.split("/", 2)[2], []).append(codec.decode(payload, encoding))
    return out


class SlowSource:
    """``frames`` frames due every ``1/fps`` s, each taking ``produce_s`` of ``clock`` to make."""

    name = "slow"
    dropped = 0

    def __init__(self, frames: int, fps: float, produce_s: float, clock: FakeClock) -> None:
        self.frames, self.period_ns, self.produce_s = frames, int(1e9 / fps), produce_s
        self.clock = clock
        self.produced = 0

    def _make(self, i: int) -> Frame:
        self.clock.advance(self.produce_s)
        self.produced += 1
        return tiny_frame(i)

    def items(self) -> Iterator[Item]:
        for i in range(self.frames):
            yield Item("frame", i * self.period_ns, lambda i=i: self._make(i))  # type: ignore[misc]

    def close(self) -> None:
        pass


def test_a_recording_is_paced_by_its_timing_and_renumbered(tmp_path: Path) -> None:
    source = McapSource(str(write_demo(tmp_path / "demo.mcap", 12, 20.0)))
    out: list[tuple[str, Any]] = []
    stats = capture.stream(source, lambda t, m: out.append((t.suffix, m)), threading.Event())
    assert [k for k, _ in out] == ["demo/control", *["frame"] * 12, "demo/control"]
    frames = [m for k, m in out if k == "frame"]
    assert [f.seq for f in frames] == list(range(12))
    assert [int(frame_arrays(f)[0][0, 0, 0]) for f in frames] == list(range(12))
    stamps = [f.stamp_ns for f in frames]
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    assert abs((stamps[-1] - stamps[0]) / 1e9 - 11 / 20) < 0.1
    marks = [m for k, m in out if k == "demo/control"]
    assert [(m.seq, m.command, m.frame_seq) for m in marks] == [(0, "start", -1), (1, "end", 11)]
    assert (stats.frames, stats.controls, stats.late) == (12, 2, 0)


def test_fps_retimes_a_recording_and_keeps_each_mark_with_its_frame(tmp_path: Path) -> None:
    recorded = McapSource(str(write_demo(tmp_path / "demo.mcap", 4, 10.0)))
    assert [(i.kind, i.offset_ns) for i in recorded.items()] == [
        ("control", 0),
        *[("frame", k * 100_000_000) for k in range(4)],
        ("control", 300_000_001),
    ]
    retimed = McapSource(str(tmp_path / "demo.mcap"), fps=200.0)
    assert [(i.kind, i.offset_ns) for i in retimed.items()] == [
        ("control", 0),
        *[("frame", k * 5_000_000) for k in range(4)],
        ("control", 15_000_000),
    ]


def test_deadlines_do_not_drift_when_producing_takes_time() -> None:
    # 30 frames at 50 fps taking 6 ms each: sleeping one period after each frame would end
    # 29 * 6 = 174 ms late; absolute deadlines put every frame exactly one period after the last.
    clock = FakeClock()
    source = SlowSource(frames=30, fps=50.0, produce_s=0.006, clock=clock)
    sent: list[tuple[int, int]] = []

    def publish(topic: keys.Topic, msg: Any) -> None:
        if isinstance(msg, Frame):
            sent.append((int(frame_arrays(msg)[0][0, 0, 0]), clock.monotonic_ns()))

    stats = capture.stream(source, publish, threading.Event(), clock=clock)
    assert [k for k, _ in sent] == list(range(30)) and stats.late == 0
    assert [t - sent[0][1] for _, t in sent] == [k * 20_000_000 for k in range(30)]


@pytest.mark.slow
def test_a_source_slower_than_the_rate_is_dropped_and_counted(router: Router) -> None:
    clock = FakeClock()
    source = SlowSource(frames=40, fps=100.0, produce_s=0.025, clock=clock)
    cfg = BusConfig(connect=(router.endpoint,), namespace="test", qos="live")
    with Bus(BusConfig(connect=(router.endpoint,), namespace="test"), "test") as listener:
        inbox = Inbox()
        listener.subscribe([keys.FRAME.key("test")], inbox)
        service = capture.CaptureService(source, clock=clock)
        serve(service, cfg, threading.Event())
        stats = service.stats
        frames = received(inbox).get("frame", [])
    # 25 ms per frame against 10 ms deadlines: of every 5 frames due, 3 find their successor due
    # by the time capture gets to them and are skipped unproduced; the last frame has no successor
    assert (stats.frames, stats.late) == (17, 23) and source.produced == 17
    assert [f.seq for f in frames] == list(range(17))


@pytest.mark.slow
def test_the_process_publishes_a_recording_as_a_camera(router: Router, tmp_path: Path) -> None:
    path = write_demo(tmp_path / "demo.mcap", 20, 20.0)
    with Bus(BusConfig(connect=(router.endpoint,), namespace="test"), "test") as listener:
        inbox = Inbox()
        listener.subscribe([f"{keys.ROOT}/test/**"], inbox)
        before = time.time_ns()
        proc = subprocess.run(
            procmem_cmd("run", "capture", "--source", f"mcap:{path}", "-e", router.endpoint, "-n", "test"),
            capture_output=True,
            text=True,
            env=ENV,
            timeout=30,
        )
        after = time.time_ns()
        got = received(inbox)
    assert proc.returncode == 0, proc.stderr
    assert "qos live" in proc.stderr
    assert "stopped after 20 frames" in proc.stderr and "dropped 0 late" in proc.stderr
    frames = got["frame"]
    assert [f.seq for f in frames] == list(range(20))
    assert [int(frame_arrays(f)[0][0, 0, 0]) for f in frames] == list(range(20))
    assert before < frames[0].stamp_ns < frames[-1].stamp_ns < after
    span_s = (frames[-1].stamp_ns - frames[0].stamp_ns) / 1e9
    assert 0.7 < span_s < 1.5  # 19 periods of 50 ms, loosely
    marks = got["demo/control"]
    assert [(m.seq, m.command, m.frame_seq) for m in marks] == [(0, "start", -1), (1, "end", 19)]
    assert before < marks[0].stamp_ns <= frames[0].stamp_ns


def test_sources_without_marks_start_with_a_reset(tmp_path: Path) -> None:
    path = tmp_path / "frames.mcap"
    with RecordingWriter(path) as w:
        for i in range(3):
            w.write_message(keys.FRAME.key("lab"), tiny_frame(i, T0), log_time_ns=T0 + i * 10_000_000)
    out: list[Any] = []
    capture.stream(McapSource(str(path)), lambda t, m: out.append(m), threading.Event())
    first = out[0]
    assert isinstance(first, DemoControl)
    assert (first.command, first.frame_seq, first.task) == ("reset", -1, f"mcap:{path}")
    assert [f.seq for f in out[1:]] == [0, 1, 2]


@pytest.mark.slow
def test_the_live_renderer_process_reports_drops_holds_its_token_and_stops_on_sigterm(
    router: Router,
) -> None:
    with Bus(BusConfig(connect=(router.endpoint,), namespace="test"), "test") as listener:
        inbox = Inbox()
        listener.subscribe([keys.FRAME.key("test")], inbox)
        args = ("--source", "sim:sort-toys:3", "--fps", "400", "--report-s", "0.2")
        with capture_process(router, *args) as proc:
            assert wait_for(lambda: "capture" in listener.alive_services(0.5), 20)
            item = inbox.get(timeout=10)
            assert item is not None
            first = codec.decode(item[1], item[2]).stamp_ns
            # wait on the frames themselves until 0.5 s of capture time (2.5 report periods) went by
            while (item := inbox.get(timeout=10)) is not None and codec.decode(
                item[1], item[2]
            ).stamp_ns < first + 500_000_000:
                pass
            assert item is not None
            err = sigterm(proc)
        assert proc.returncode == 0, err
        progress = re.findall(r"capture: (\d+) frames \(.*dropped (\d+) late", err)
        assert len(progress) >= 2, err  # periodic lines, then the one at exit
        assert "stopped after" in err.splitlines()[-1]
        frames, late = map(int, progress[-1])
        # a 320x240 render takes longer than 2.5 ms here, so most frames due were skipped
        assert frames >= 1 and late > frames, err
        assert wait_for(lambda: "capture" not in listener.alive_services(0.5), 5)


@pytest.mark.skipif(importlib.util.find_spec("pyrealsense2") is not None, reason="pyrealsense2 is installed")
@pytest.mark.slow
def test_realsense_without_its_package_says_so_in_one_line() -> None:
    proc = subprocess.run(
        procmem_cmd("run", "capture", "--source", "realsense"), capture_output=True, text=True, timeout=30
    )
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        "procmem: error: the realsense source needs the pyrealsense2 package: pip install 'procmem[realsense]'"
    ]


@pytest.mark.parametrize(
    ("spec", "message"),
    [("webcam", "invalid --source 'webcam'"), ("mcap:/nonexistent.mcap", "/nonexistent.mcap: no such file")],
)
@pytest.mark.slow
def test_bad_sources_fail_in_one_line(spec: str, message: str) -> None:
    proc = subprocess.run(
        procmem_cmd("run", "capture", "--source", spec), capture_output=True, text=True, timeout=30
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("procmem: error: ") and message in lines[0], lines


def test_capture_defaults_to_live_qos_unless_told_otherwise(monkeypatch: pytest.MonkeyPatch) -> None:
    import argparse

    from procmem import bus

    parser = argparse.ArgumentParser()
    bus.add_bus_args(parser)
    monkeypatch.delenv("PROCMEM_QOS", raising=False)
    assert capture.CaptureService.bus_config(parser.parse_args([])).qos == "live"
    assert (
        capture.CaptureService.bus_config(parser.parse_args(["--qos", "deterministic"])).qos
        == "deterministic"
    )
    monkeypatch.setenv("PROCMEM_QOS", "deterministic")
    assert capture.CaptureService.bus_config(parser.parse_args([])).qos == "deterministic"
    assert capture.CaptureService.bus_config(parser.parse_args(["--qos", "live"])).qos == "live"


def test_loop_replays_a_finite_source_as_one_endless_camera(tmp_path: Path) -> None:
    source = McapSource(str(write_demo(tmp_path / "demo.mcap", 3, 10.0)))
    offsets = [(i.kind, i.offset_ns) for i in itertools.islice(capture.looped(source, True), 10)]
    # each pass starts one frame gap (100 ms) after the last item of the previous one
    assert offsets == [
        ("control", 0),
        *[("frame", k * 100_000_000) for k in range(3)],
        ("control", 200_000_001),
        ("control", 300_000_001),
        *[("frame", 300_000_001 + k * 100_000_000) for k in range(3)],
        ("control", 500_000_002),
    ]
    stop = threading.Event()
    out: list[Any] = []

    def publish(topic: keys.Topic, msg: Any) -> None:
        out.append(msg)
        if sum(isinstance(m, Frame) for m in out) == 5:
            stop.set()

    fast = McapSource(str(write_demo(tmp_path / "fast.mcap", 3, 20.0)))
    capture.stream(fast, publish, stop, loop=True)
    frames = [m for m in out if isinstance(m, Frame)]
    assert [f.seq for f in frames] == list(range(5))
    assert [int(frame_arrays(f)[0][0, 0, 0]) for f in frames] == [0, 1, 2, 0, 1]
    marks = [(m.seq, m.command, m.frame_seq) for m in out if isinstance(m, DemoControl)]
    assert marks == [(0, "start", -1), (1, "end", 2), (2, "start", 2)]


def first_frames(
    source: Any, n: int, clock: FakeClock | None = None
) -> tuple[list[Any], capture.CaptureStats]:
    """What ``stream`` publishes until ``n`` frames went out."""
    stop = threading.Event()
    out: list[Any] = []

    def publish(topic: keys.Topic, msg: Any) -> None:
        out.append(msg)
        if sum(isinstance(m, Frame) for m in out) == n:
            stop.set()

    if clock is None:
        return out, capture.stream(source, publish, stop)
    return out, capture.stream(source, publish, stop, clock=clock)


def test_the_renderer_is_a_live_source_with_its_demonstration_marks() -> None:
    from procmem.adapters.sim import sim_frame
    from procmem.core.sim import SimConfig, Simulation

    out, stats = first_frames(SimSource("water-flower:1", fps=10.0), 3)
    assert isinstance(out[0], DemoControl)
    assert (out[0].command, out[0].task, out[0].frame_seq) == ("start", "water-flower", -1)
    frames = out[1:]
    sim = Simulation(SimConfig(scenario="water-flower", seed=1, fps=10.0))
    assert [f.color for f in frames] == [sim_frame(sim, i)[0].color for i in range(3)]
    assert [f.seq for f in frames] == [0, 1, 2] and stats.late == 0
    assert (frames[0].width, frames[0].height, frames[0].frame_id) == (320, 240, "sim_camera")


def test_a_renderer_slower_than_the_rate_drops_frames_instead_of_falling_behind() -> None:
    clock = FakeClock()
    source = SimSource("sort-toys:3", fps=400.0)
    render, rendered = source._render, []

    def slow_render(sim: Any, seq: int) -> Frame:  # a render takes 10 ms, four frame periods at 400 fps
        clock.advance(0.010)
        rendered.append(seq)
        return render(sim, seq)

    source._render = slow_render  # type: ignore[method-assign]
    out, stats = first_frames(source, 6, clock)
    frames = [m for m in out if isinstance(m, Frame)]
    assert [f.seq for f in frames] == list(range(6))
    # the frames due during a render are skipped, never rendered: capture keeps up with the camera
    assert rendered == [0, 4, 8, 12, 16, 20] and stats.late == 15


@pytest.mark.parametrize(
    ("spec", "message"),
    [("sim:cook-pasta", "invalid sim scenario 'cook-pasta'"), ("sim:random:x", "invalid sim seed 'x'")],
)
def test_bad_sim_specs_are_config_errors(spec: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        open_source(spec)


@pytest.mark.slow
def test_the_process_publishes_a_tum_folder_as_a_camera(router: Router) -> None:
    with Bus(BusConfig(connect=(router.endpoint,), namespace="test"), "test") as listener:
        inbox = Inbox()
        listener.subscribe([f"{keys.ROOT}/test/**"], inbox)
        spec = f"tum:{FIXTURES / 'tum'}"
        proc = subprocess.run(
            procmem_cmd(
                "run", "capture", "--source", spec, "-e", router.endpoint, "-n", "test", "--fps", "10"
            ),
            capture_output=True,
            text=True,
            env=ENV,
            timeout=30,
        )
        got = received(inbox)
    assert proc.returncode == 0, proc.stderr
    assert [(m.command, m.frame_seq, m.task) for m in got["demo/control"]] == [("reset", -1, spec)]
    frames = got["frame"]
    assert [f.seq for f in frames] == [0, 1]
    assert {(f.width, f.height, f.depth_scale, f.fx, f.frame_id) for f in frames} == {
        (640, 480, 5000.0, 520.9, "tum_fr2")
    }
    assert 0.05 < (frames[1].stamp_ns - frames[0].stamp_ns) / 1e9 < 0.3  # one 100 ms period, loosely


def test_an_undecodable_recorded_frame_is_skipped_and_counted(tmp_path: Path) -> None:
    path = tmp_path / "damaged.mcap"
    with RecordingWriter(path) as w:
        for i in range(3):
            stamp = T0 + i * 20_000_000
            if i == 1:
                w.write(
                    keys.FRAME.key("default"),
                    b"\xc1 damaged",
                    codec.encoding_of(Frame),
                    log_time_ns=stamp,
                    publish_time_ns=stamp,
                )
            else:
                w.write_message(keys.FRAME.key("default"), tiny_frame(i, stamp), log_time_ns=stamp)
    out: list[Any] = []
    stats = capture.stream(McapSource(str(path)), lambda t, m: out.append(m), threading.Event())
    frames = [m for m in out if isinstance(m, Frame)]
    assert [(f.seq, int(frame_arrays(f)[0][0, 0, 0])) for f in frames] == [(0, 0), (1, 2)]
    assert (stats.rejected, stats.frames) == (1, 2)
    assert "1 undecodable" in stats.line()


@pytest.mark.slow
def test_a_standby_camera_holds_its_token_publishes_nothing_and_stops_on_sigterm(router: Router) -> None:
    with Bus(BusConfig(connect=(router.endpoint,), namespace="test"), "test") as listener:
        inbox = Inbox()
        listener.subscribe([listener.key("**")], inbox)
        with capture_process(router, "--source", "none") as proc:
            assert wait_for(lambda: "capture" in listener.alive_services(0.5), 20)
            assert inbox.get(timeout=1.0) is None
            err = sigterm(proc)
        assert proc.returncode == 0, err


def test_the_reader_thread_keeps_order_hands_on_errors_and_stops() -> None:
    def slow_then_broken() -> Iterator[int]:
        yield from range(20)
        time.sleep(0.05)  # a slow read: opening the next pass of a recording
        raise ValueError("corrupt chunk")

    stop = threading.Event()
    got: list[int] = []
    with pytest.raises(ValueError, match="corrupt chunk"):
        got.extend(capture.prefetched(slow_then_broken(), stop, depth=3))  # type: ignore[arg-type]
    assert got == list(range(20))
    endless = capture.prefetched(itertools.count(), stop)  # type: ignore[arg-type]
    assert next(endless) == 0
    stop.set()  # a stopped capture ends its reader: nothing more comes, even from an endless source
    assert list(endless) == []
    deadline = time.monotonic() + 5.0
    while any(t.name == "capture-reader" for t in threading.enumerate()) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not any(t.name == "capture-reader" for t in threading.enumerate())
