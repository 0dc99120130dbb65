"""The reader: log-time order, filters, summary, and one-line errors for damaged files."""

from __future__ import annotations

from pathlib import Path

import pytest

from procmem.errors import RecordingError
from procmem.recording.reader import open_recording
from procmem.recording.writer import RecordingWriter
from procmem.wire import messages as m

CONTROL = "procmem/default/demo/control"
ACKS = "procmem/default/ack/x"


def write_sample(path: Path, n: int = 200, chunk_size: int = 2000) -> None:
    """Two channels, interleaved, small chunks so the file has many of them."""
    with RecordingWriter(path, chunk_size=chunk_size) as w:
        for i in range(n):
            key = CONTROL if i % 10 == 0 else ACKS
            msg = m.Ack(
                seq=i,
                service="x",
                frame_seq=i,
                controls=None,
                emitted=None,
                stream=None,
                qos="deterministic",
                dropped={},
            )
            w.write_message(key, msg, log_time_ns=1_000 + 10 * i)


def test_messages_come_back_in_log_time_order_with_filters(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    write_sample(path)
    rec = open_recording(path)
    assert not rec.truncated
    got = list(rec.messages())
    assert [g.log_time_ns for g in got] == [1_000 + 10 * i for i in range(200)]
    assert {g.key for g in got} == {CONTROL, ACKS}
    assert all(g.encoding == "application/msgpack;schema=Ack/2" for g in got)
    assert [g.sequence for g in got] == list(range(200))
    assert len(list(rec.messages(keys="procmem/*/demo/**"))) == 20
    window = list(rec.messages(start_ns=1_100, end_ns=1_200))
    assert [g.log_time_ns for g in window] == list(range(1_100, 1_201, 10))


def test_summary_counts_channels_bytes_and_times(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    write_sample(path)
    s = open_recording(path).summary()
    assert s.message_count == 200 and s.chunk_count > 1 and s.compression == ["zstd"]
    assert (s.start_ns, s.end_ns, s.duration_ns) == (1_000, 2_990, 1_990)
    by_key = {c.key: c for c in s.channels}
    assert by_key[CONTROL].count == 20 and by_key[ACKS].count == 180
    assert by_key[CONTROL].schema == "Ack/2" and s.schemas == ["Ack/2"]
    total = sum(len(g.payload) for g in open_recording(path).messages())
    assert sum(c.bytes for c in s.channels) == total


def test_a_file_cut_short_still_yields_its_complete_chunks(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    write_sample(path)
    data = path.read_bytes()
    whole = [g.log_time_ns for g in open_recording(path).messages()]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    rec = open_recording(cut)
    got = [g.log_time_ns for g in rec.messages()]
    assert rec.truncated
    assert 0 < len(got) < len(whole) and got == whole[: len(got)]


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"hello world, not mcap", "not an MCAP file"),
        (b"", "not an MCAP file"),
        (b"\x89MCAP0\r\n\x01\x10", "truncated"),
    ],
)
def test_bad_files_raise_one_line(tmp_path: Path, content: bytes, words: str) -> None:
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    with pytest.raises(RecordingError, match=words) as info:
        open_recording(path)
    assert "\n" not in str(info.value)


def test_a_corrupt_chunk_is_reported_with_its_offset(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    write_sample(path)
    data = bytearray(path.read_bytes())
    data[300:310] = b"x" * 10
    path.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match="corrupt MCAP file .* at byte"):
        list(open_recording(path).messages())


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="no such file"):
        open_recording(tmp_path / "nope.mcap")
