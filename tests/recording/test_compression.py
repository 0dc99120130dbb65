"""Chunk compression: zstd (default), lz4 and none hold the same bytes; a damaged uncompressed
chunk is still caught (its CRC); ``procmem sim --compression none`` renders the same messages."""

from __future__ import annotations

import dataclasses
import subprocess
from pathlib import Path

import pytest

from procmem.errors import RecordingError
from procmem.recording.reader import open_recording
from procmem.recording.writer import COMPRESSIONS, RecordingWriter
from procmem.wire import messages as m
from tests.conftest import procmem_cmd
from tests.examples import EXAMPLES

KEY = "procmem/default/ack/x"


def write(path: Path, compression: str) -> None:
    with RecordingWriter(path, chunk_size=2000, compression=compression) as w:
        for i in range(100):
            ack = dataclasses.replace(EXAMPLES[m.Ack], seq=i, frame_seq=i)
            w.write_message(KEY, ack, log_time_ns=1_000 + 10 * i)


def content(path: Path) -> list[tuple[str, bytes, str, int]]:
    return [(r.key, r.payload, r.encoding, r.log_time_ns) for r in open_recording(path).messages()]


@pytest.mark.parametrize("compression", sorted(COMPRESSIONS))
def test_every_compression_reads_back_the_same_bytes(tmp_path: Path, compression: str) -> None:
    write(tmp_path / "zstd.mcap", "zstd")
    write(tmp_path / "x.mcap", compression)
    assert content(tmp_path / "x.mcap") == content(tmp_path / "zstd.mcap")
    summary = open_recording(tmp_path / "x.mcap").summary()
    assert summary.compression == [compression]


def test_an_unknown_compression_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="brotli"):
        RecordingWriter(tmp_path / "a.mcap", compression="brotli")
    assert not (tmp_path / "a.mcap").exists()


def test_a_damaged_uncompressed_chunk_is_reported(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    write(path, "none")
    data = bytearray(path.read_bytes())
    data[300:310] = b"x" * 10
    path.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match="corrupt MCAP file .* at byte"):
        list(open_recording(path).messages())


@pytest.mark.slow
def test_sim_renders_the_same_messages_uncompressed(tmp_path: Path) -> None:
    base = ("sim", "--scenario", "toast-bread", "--seed", "3", "--executions", "1")
    for name, extra in (("zstd.mcap", ()), ("none.mcap", ("--compression", "none"))):
        r = subprocess.run(
            procmem_cmd(*base, *extra, "--out", str(tmp_path / name)), capture_output=True, text=True
        )
        assert r.returncode == 0, r.stderr
    assert content(tmp_path / "none.mcap") == content(tmp_path / "zstd.mcap")
    assert (tmp_path / "none.mcap").stat().st_size > (tmp_path / "zstd.mcap").stat().st_size
