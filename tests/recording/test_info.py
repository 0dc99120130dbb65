"""``procmem info`` and bad files on the command line: one line on stderr, exit code 1."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from tests.conftest import Router, procmem_cmd
from tests.recording.pipeline import demo_messages, write_recording


def procmem(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        procmem_cmd(*args),
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PROCMEM_LOG": "warning"},
    )


def test_info_describes_channels(tmp_path: Path) -> None:
    items = demo_messages(30)
    path = write_recording(tmp_path / "a.mcap", items)
    done = procmem("info", str(path))
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert f"Messages:          {len(items)}\n" in out and "Duration:          0.310s" in out
    assert "zstd" in out and "Schemas:           DemoControl/1, Frame/2" in out
    frame_line = next(line for line in out.splitlines() if "procmem/default/frame " in line)
    assert "Count: 30" in frame_line and "Schema: Frame/2" in frame_line and "Rate: 100.00 Hz" in frame_line


def damaged(tmp_path: Path, kind: str) -> Path:
    good = write_recording(tmp_path / "good.mcap", demo_messages(300), chunk_size=4096)
    data = bytearray(good.read_bytes())
    path = tmp_path / f"{kind}.mcap"
    if kind == "truncated":
        data = data[: len(data) // 2]
    elif kind == "corrupt":
        data[len(data) // 3 : len(data) // 3 + 64] = bytes(64)
    elif kind == "not-mcap":
        data = bytearray(b"PK\x03\x04 this is a zip file, not a recording")
    elif kind == "missing":
        return path
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("command", ["info", "replay"])
@pytest.mark.parametrize("kind", ["truncated", "corrupt", "not-mcap", "missing"])
@pytest.mark.slow
def test_bad_files_give_one_line_and_exit_2(router: Router, tmp_path: Path, kind: str, command: str) -> None:
    path = damaged(tmp_path, kind)
    args = [command, str(path)] + (["--rate", "0", "-e", router.endpoint] if command == "replay" else [])
    done = procmem(*args)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("procmem: error: "), done.stderr
    assert str(path) in lines[0]
