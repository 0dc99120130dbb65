"""``procmem record`` as a real process: byte-exact round trip, SIGTERM finishes, SIGKILL keeps chunks."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from procmem.bus import Bus, BusConfig, wait_for
from procmem.errors import RecordingError
from procmem.recording.reader import open_recording
from procmem.wire import codec, schema
from procmem.wire import messages as m
from tests.conftest import Router, procmem_cmd
from tests.recording.pipeline import frame

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds

ENV = {**os.environ, "PROCMEM_LOG": "warning"}

ACK = m.Ack(
    seq=0, service="x", frame_seq=0, controls=None, emitted=None, stream=None, qos="deterministic", dropped={}
)


@contextmanager
def recorder(router: Router, path: Path, *extra: str) -> Iterator[subprocess.Popen[str]]:
    cmd = procmem_cmd("record", "-o", str(path), "-e", router.endpoint, "--namespace", "test", *extra)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        with Bus(BusConfig(connect=(router.endpoint,), namespace="test"), "probe") as bus:
            assert wait_for(lambda: "record" in bus.alive_services(0.5), 15.0), proc.stderr
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(10)


def traffic(n: int) -> list[tuple[str, bytes, str]]:
    """(key suffix, payload, encoding) of frames and marks, in publication order."""
    out = [
        (
            "demo/control",
            *codec.encode(m.DemoControl(seq=0, stamp_ns=1, command="start", task="t", frame_seq=-1)),
        )
    ]
    out += [("frame", *codec.encode(frame(i, 1_000 + i, size=(32, 24)))) for i in range(n)]
    return out


def publish(bus: Bus, items: list[tuple[str, bytes, str]]) -> None:
    for suffix, payload, encoding in items:
        bus.put(bus.key(suffix), payload, encoding)


def readable(path: Path) -> list:
    try:
        return list(open_recording(path).messages())
    except RecordingError:
        return []


def test_record_then_replay_is_byte_exact_per_key(router: Router, tmp_path: Path) -> None:
    path = tmp_path / "rec.mcap"
    sent = traffic(25)
    cfg = BusConfig(connect=(router.endpoint,), namespace="test")
    with recorder(router, path) as proc, Bus(cfg, "pub") as bus:
        publish(bus, sent)
        bus.put(bus.key("raw"), b"not procmem", "text/plain")
        bus.publish_to(
            bus.key("ack/someone"),
            ACK,
        )
        # the recorder flushes every 0.5 s, so its file becomes readable while it runs
        assert wait_for(lambda: len(readable(path)) == len(sent), 15.0)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err
    assert "recorded 26 messages" in out and "skipped procmem/test/raw: 1" in out
    rec = open_recording(path)
    assert not rec.truncated  # SIGTERM finished the file: footer and summary are there
    got = list(rec.messages())
    assert [(g.key, g.payload, g.encoding) for g in got] == [(f"procmem/test/{s}", p, e) for s, p, e in sent]
    frame_channel = next(c for c in rec.channels.values() if c.topic == "procmem/test/frame")
    assert frame_channel.message_encoding == "msgpack"
    assert frame_channel.metadata["zenoh_encoding"] == codec.encoding_of(m.Frame)
    assert rec.schemas[frame_channel.schema_id].data == schema.schema_text(m.Frame).encode()

    replayed: list[tuple[str, bytes, str]] = []
    lock = threading.Lock()
    with Bus(BusConfig(connect=(router.endpoint,), namespace="other"), "sink") as sink:
        session = sink.session
        assert session is not None

        def listener(s) -> None:  # type: ignore[no-untyped-def]
            with lock:
                replayed.append((str(s.key_expr), s.payload.to_bytes(), str(s.encoding)))

        session.declare_subscriber("procmem/other/**", listener)
        cmd = procmem_cmd("replay", str(path), "--rate", "0", "-e", router.endpoint, "--namespace", "other")
        done = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=60)
        assert done.returncode == 0, done.stderr
        assert wait_for(lambda: len(replayed) == len(sent), 10.0)
    assert replayed == [(f"procmem/other/{s}", p, e) for s, p, e in sent]


def test_a_killed_recorder_leaves_its_complete_chunks(router: Router, tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    sent = traffic(30)
    cfg = BusConfig(connect=(router.endpoint,), namespace="test")
    with recorder(router, path) as proc, Bus(cfg, "pub") as bus:
        publish(bus, sent[:20])
        assert wait_for(lambda: len(readable(path)) == 20, 15.0)
        publish(bus, sent[20:])
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    rec = open_recording(path)
    assert rec.truncated
    got = [(g.key, g.payload) for g in rec.messages()]
    assert len(got) >= 20
    assert got == [(f"procmem/test/{s}", p) for s, p, _ in sent[: len(got)]]


def test_duration_ends_the_recording_with_a_finished_file(router: Router, tmp_path: Path) -> None:
    path = tmp_path / "short.mcap"
    with recorder(router, path, "--duration", "1") as proc:
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "recorded 0 messages" in out
    assert not open_recording(path).truncated


def test_keys_select_what_is_recorded_even_acks(router: Router, tmp_path: Path) -> None:
    path = tmp_path / "keys.mcap"
    cfg = BusConfig(connect=(router.endpoint,), namespace="test")
    ack = ACK
    with recorder(router, path, "--keys", "frame", "--keys", "ack/**") as proc, Bus(cfg, "pub") as bus:
        publish(bus, traffic(3))  # a mark (not selected) and three frames
        bus.publish_to(bus.key("ack/x"), ack)
        assert wait_for(lambda: len(readable(path)) == 4, 15.0)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err
    keys = [g.key for g in open_recording(path).messages()]
    assert keys == ["procmem/test/frame"] * 3 + ["procmem/test/ack/x"]
