"""``procmem sim`` end to end: real processes writing real MCAP files, read back with the reader."""

from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest

from procmem.core.tasks import TASKS
from procmem.recording.reader import open_recording
from procmem.wire import codec
from tests.conftest import ROOT, procmem_cmd
from tests.images import imread

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds


def sim(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(procmem_cmd("sim", *args), capture_output=True, text=True, timeout=120)


def read(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with open_recording(path) as rec:
        for m in rec.messages():
            msg = codec.decode(m.payload, m.encoding)
            assert m.log_time_ns == msg.stamp_ns
            out.setdefault(m.key.split("/", 2)[2], []).append(msg)
    return out


def test_list_names_every_scenario() -> None:
    r = sim("--list")
    assert r.returncode == 0 and r.stdout.split() == [*TASKS, "random"]


def test_demonstration_file_is_framed_by_marks_and_byte_identical(tmp_path: Path) -> None:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    args = ("--scenario", "sort-toys", "--seed", "4", "--fps", "8", "--distractors", "1")
    assert sim(*args, "--out", str(a)).returncode == 0
    assert sim(*args, "--out", str(b)).returncode == 0
    assert a.read_bytes() == b.read_bytes()
    got = read(a)
    frames, truths, marks = got["frame"], got["truth"], got["demo/control"]
    assert [f.seq for f in frames] == list(range(len(frames))) == [t.seq for t in truths]
    assert [f.stamp_ns for f in frames] == [t.stamp_ns for t in truths]
    steps = sorted({t.stamp_ns for t in truths})
    assert all(q - p == 125_000_000 for p, q in zip(steps, steps[1:], strict=False))
    f = frames[0]
    assert (f.width, f.height, f.color_encoding, f.depth_scale) == (320, 240, "bgr8", 1000.0)
    assert (f.fx, f.cx, f.cy) == (285.1711, 159.5, 119.5)
    assert [(m.command, m.task, m.frame_seq) for m in marks] == [
        ("start", "sort-toys", -1),
        ("end", "sort-toys", frames[-1].seq),
    ]
    seen = [(t.object, t.action) for t in truths if t.execution >= 0]
    assert list(dict.fromkeys(seen)) == list(TASKS["sort-toys"])
    assert sim(*args[:4], "--fps", "8", "--out", str(b)).returncode == 0
    assert a.read_bytes() != b.read_bytes()  # distractors change the scene


def test_cue_starts_with_reset_and_random_has_no_marks(tmp_path: Path) -> None:
    cue, rnd = tmp_path / "cue.mcap", tmp_path / "rnd.mcap"
    assert (
        sim("--scenario", "pour-bottle", "--executions", "1", "--fps", "8", "--out", str(cue)).returncode == 0
    )
    got = read(cue)
    assert [(m.command, m.frame_seq) for m in got["demo/control"]] == [("reset", -1)]
    assert {t.action for t in got["truth"]} == {"idle", "grasp"}
    r = sim("--scenario", "random", "--executions", "3", "--fps", "5", "--size", "640x480", "--out", str(rnd))
    assert r.returncode == 0
    got = read(rnd)
    assert "demo/control" not in got and got["frame"][0].width == 640 and got["frame"][0].fx == 570.3422


def test_bad_input_is_one_line_and_leaves_no_file(tmp_path: Path) -> None:
    out = tmp_path / "x.mcap"
    for args in (
        ("--scenario", "juggle", "--out", str(out)),
        ("--scenario", "random", "--fps", "0", "--out", str(out)),
        ("--scenario", "random", "--out", str(tmp_path / "missing" / "x.mcap")),
    ):
        r = sim(*args)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("procmem: error:")
    assert list(tmp_path.iterdir()) == []


def test_a_bundled_recording_regenerates_byte_identical(tmp_path: Path) -> None:
    """The README's command for the smallest cue file reproduces the committed file exactly."""
    name = "recordings/cue/water-flower-cue1.mcap"
    readme = (ROOT / "recordings" / "README.md").read_text()
    line = next(ln for ln in readme.splitlines() if f"--out {name}" in ln)
    command = re.search(r"`procmem (sim [^`]+)`", line)
    assert command is not None
    args = shlex.split(command.group(1).replace(name, str(tmp_path / "again.mcap")))
    r = subprocess.run(procmem_cmd(*args), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "again.mcap").read_bytes() == (ROOT / name).read_bytes()


def test_contact_sheet_and_benchmark_run(tmp_path: Path) -> None:

    sheet = tmp_path / "sheet.png"
    r = sim("--contact-sheet", str(sheet), "--seed", "2")
    assert r.returncode == 0, r.stderr
    img = imread(sheet)
    assert img.shape == (4 * 124, 4 * 324, 3)  # a row per task, a colour|depth tile per execution
    r = subprocess.run(
        procmem_cmd("bench", "sim", "--frames", "3", "--size", "320x240"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert re.match(r"320x240: raster [\d.]+ ms = \d+ fps \(cpu [\d.]+ ms\)", r.stdout)
    assert sim("--contact-sheet", str(tmp_path / "missing" / "s.png")).returncode == 2
