"""``procmem import``: real TUM and PCL frames into MCAP, replayed over a real router; bad input."""

from __future__ import annotations

import shutil
import subprocess
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from procmem.adapters.frames import frame_arrays
from procmem.bus import Bus, BusConfig
from procmem.recording.importers import associate
from procmem.recording.reader import open_recording
from procmem.wire import codec
from tests.conftest import FIXTURES, Router, procmem_cmd

TUM = FIXTURES / "tum"
PCL = FIXTURES / "pcl"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(procmem_cmd("import", *args), capture_output=True, text=True, timeout=60)


def frames(path: Path) -> list:
    with open_recording(path) as rec:
        return [codec.decode(m.payload, m.encoding) for m in rec.messages()]


def test_association_is_nearest_unique_and_bounded() -> None:
    rgb = [(1.00, "a"), (1.03, "b"), (1.06, "c"), (2.0, "far")]
    depth = [(1.01, "x"), (1.02, "y"), (1.065, "z")]
    assert associate(rgb, depth, 0.02) == [(0, 0), (1, 1), (2, 2)]
    assert associate(rgb, depth, 0.005) == [(2, 2)]
    assert associate(rgb, [], 0.02) == []


def test_tum_folder_imports_with_scale_intrinsics_and_stamps(tmp_path: Path) -> None:
    out = tmp_path / "desk.mcap"
    r = run("tum", str(TUM), "-o", str(out))
    assert r.returncode == 0, r.stderr
    got = frames(out)
    assert [f.seq for f in got] == [0, 1]
    assert [f.stamp_ns for f in got] == [1311868164363181000, 1311868164399026000]
    f = got[0]
    assert (f.width, f.height, f.depth_scale, f.fx, f.fy, f.cx, f.cy) == (
        640,
        480,
        5000.0,
        520.9,
        521.0,
        325.1,
        249.7,
    )
    colour, depth = frame_arrays(f)
    assert np.array_equal(colour, cv2.imread(str(TUM / "rgb/1311868164.363181.png")))
    assert np.array_equal(depth, cv2.imread(str(TUM / "depth/1311868164.373557.png"), cv2.IMREAD_UNCHANGED))
    metres = depth[depth > 0] / f.depth_scale
    assert 0.5 < float(np.median(metres)) < 3.0  # a desk seen from a person's height
    r = run("tum", str(TUM), "--camera", "fr1", "-o", str(out))
    assert r.returncode == 0 and frames(out)[0].fx == 517.3


def test_pcl_pairs_import(tmp_path: Path) -> None:
    out = tmp_path / "pcl.mcap"
    r = run("pairs", str(PCL), "--fps", "10", "-o", str(out))
    assert r.returncode == 0, r.stderr
    (f,) = frames(out)
    assert (f.width, f.height, f.depth_scale, f.fx, f.cx) == (640, 480, 1000.0, 525.0, 319.5)
    _, depth = frame_arrays(f)
    assert np.array_equal(
        depth, cv2.imread(str(PCL / "milk_cartoon_all_small_clorox_depth.png"), cv2.IMREAD_UNCHANGED)
    )


def test_imported_frames_replay_on_the_bus(router: Router, tmp_path: Path) -> None:
    out = tmp_path / "desk.mcap"
    assert run("tum", str(TUM), "-o", str(out)).returncode == 0
    got: list[bytes] = []
    lock = threading.Lock()
    with Bus(BusConfig(connect=(router.endpoint,), namespace="real"), "sink") as sink:
        assert sink.session is not None

        def listener(s) -> None:  # type: ignore[no-untyped-def]
            with lock:
                got.append(s.payload.to_bytes())

        sink.session.declare_subscriber("procmem/real/frame", listener)
        cmd = procmem_cmd("replay", str(out), "--rate", "0", "-e", router.endpoint, "--namespace", "real")
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        deadline = time.monotonic() + 10
        while len(got) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
    with open_recording(out) as rec:
        assert got == [m.payload for m in rec.messages()]


def broken_copy(tmp_path: Path, how: str) -> Path:
    folder = tmp_path / "tum"
    shutil.copytree(TUM, folder)
    second = folder / "rgb/1311868164.399026.png"
    if how == "missing":
        second.unlink()
    elif how == "unreadable":
        second.write_bytes(b"not a png")
    elif how == "size":
        cv2.imwrite(str(second), cv2.imread(str(second))[:240, :320])
    elif how == "no list":
        (folder / "depth.txt").unlink()
    return folder


@pytest.mark.parametrize("how", ["missing", "unreadable", "size", "no list"])
def test_bad_tum_folder_is_one_line_and_leaves_no_file(tmp_path: Path, how: str) -> None:
    folder = broken_copy(tmp_path, how)
    out = tmp_path / "out" / "x.mcap"
    out.parent.mkdir()
    r = run("tum", str(folder), "-o", str(out))
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and r.stderr.startswith("procmem: error:"), (
        r.stderr
    )
    assert list(out.parent.iterdir()) == []


def test_bad_pairs_input_and_unwritable_output(tmp_path: Path) -> None:
    folder = tmp_path / "pcl"
    shutil.copytree(PCL, folder)
    (folder / "intrinsics.json").write_text("{fx: 1")
    for args in (
        ("pairs", str(folder), "-o", str(tmp_path / "a.mcap")),
        ("pairs", str(PCL), "-o", str(tmp_path / "missing" / "a.mcap")),
        ("pairs", str(tmp_path / "nowhere"), "-o", str(tmp_path / "a.mcap")),
    ):
        r = run(*args)
        assert r.returncode == 1 and r.stderr.count("\n") == 1 and r.stderr.startswith("procmem: error:"), (
            r.stderr
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pcl"]
