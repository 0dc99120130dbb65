"""Lockstep replay over a real router with a service run by the real ``serve`` loop."""

from __future__ import annotations

from pathlib import Path

import msgpack
import pytest

from procmem.bus import Bus, BusConfig, wait_for
from procmem.errors import TransportError
from procmem.recording.replay import ReplayOptions, replay
from procmem.wire import codec
from procmem.wire import messages as m
from tests.recording.pipeline import Echo, demo_messages, frame, served, write_recording


def expected_order(items: list) -> list[tuple[str, int]]:
    return [(key.split("/", 2)[2], msg.seq) for key, msg, _ in items]


@pytest.mark.parametrize("window", [1, 4])
@pytest.mark.slow
def test_lockstep_delivers_every_message_in_order_run_after_run(
    tmp_path: Path, bus_cfg: BusConfig, window: int
) -> None:
    first, second = demo_messages(30), demo_messages(12, task="pour-bottle")
    paths = [write_recording(tmp_path / "a.mcap", first), write_recording(tmp_path / "b.mcap", second)]
    options = ReplayOptions(lockstep=True, window=window, ack_from="echo", stall_timeout_s=20)
    runs = []
    for _ in range(2):
        echo = Echo()
        with served(echo, bus_cfg), Bus(bus_cfg, "replay") as bus:
            stats = replay(bus, paths, options)
            runs.append(list(echo.received))
        assert stats.frames == 42 and stats.controls == 8 and stats.terminal == "echo"
        assert echo.controls == 4  # the last stream's marks (counts restart with each stream)
    assert runs[0] == runs[1] == expected_order(first) + expected_order(second)


@pytest.mark.parametrize("window", [1, 3])
@pytest.mark.slow
def test_frames_wait_for_acks_and_a_stall_names_the_service_and_frame(
    tmp_path: Path, bus_cfg: BusConfig, window: int
) -> None:
    path = write_recording(tmp_path / "a.mcap", demo_messages(20))
    echo = Echo(ack_until=4)
    options = ReplayOptions(lockstep=True, window=window, ack_from="echo", stall_timeout_s=1.0)
    with served(echo, bus_cfg), Bus(bus_cfg, "replay") as bus:
        with pytest.raises(TransportError, match=r"no ack from echo .* frame 5\b"):
            replay(bus, [path], options)
        frames = [seq for key, seq in echo.received if key == "frame"]
    # frames 0..4 are acknowledged, so exactly W more may be in flight: 5 .. 4+W
    assert frames == list(range(5 + window))


def test_lockstep_needs_a_live_terminal(tmp_path: Path, bus_cfg: BusConfig) -> None:
    path = write_recording(tmp_path / "a.mcap", demo_messages(3))
    with Bus(bus_cfg, "replay") as bus, pytest.raises(TransportError, match="none of memory, voting"):
        replay(bus, [path], ReplayOptions(lockstep=True))


@pytest.mark.slow
def test_served_service_rejects_bad_payloads_counts_them_and_keeps_serving(bus_cfg: BusConfig) -> None:
    echo = Echo()
    key = f"procmem/{bus_cfg.namespace}/frame"
    good = frame(7, 123)
    payload, encoding = codec.encode(good)
    body = msgpack.unpackb(payload)
    body["schema"] = "Frame/9"
    wrong_version = msgpack.packb(body, use_bin_type=True)
    with served(echo, bus_cfg) as result, Bus(bus_cfg, "sender") as bus:
        bus.put(key, b"\xc1 definitely not msgpack", encoding)
        bus.put(key, wrong_version, encoding)
        bus.put(
            key,
            codec.encode(m.DemoControl(seq=0, stamp_ns=1, command="start", task="t", frame_seq=-1))[0],
            encoding,
        )
        bus.put(key, payload, encoding)
        assert wait_for(lambda: echo.received == [("frame", 7)], 10.0), echo.received
    (rejections,) = result
    assert rejections.counts == {"not_msgpack": 1, "version": 1, "encoding": 1}
