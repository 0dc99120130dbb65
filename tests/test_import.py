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
from tests.images import imread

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


@pytest.mark.slow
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
    assert np.array_equal(colour, imread(TUM / "rgb/1311868164.363181.png"))
    assert np.array_equal(depth, imread(TUM / "depth/1311868164.373557.png", cv2.IMREAD_UNCHANGED))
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
        depth, imread(PCL / "milk_cartoon_all_small_clorox_depth.png", cv2.IMREAD_UNCHANGED)
    )


@pytest.mark.slow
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
        cv2.imwrite(str(second), imread(second)[:240, :320])
    elif how == "no list":
        (folder / "depth.txt").unlink()
    return folder


@pytest.mark.parametrize("how", ["missing", "unreadable", "size", "no list"])
@pytest.mark.slow
def test_bad_tum_folder_is_one_line_and_leaves_no_file(tmp_path: Path, how: str) -> None:
    folder = broken_copy(tmp_path, how)
    out = tmp_path / "out" / "x.mcap"
    out.parent.mkdir()
    r = run("tum", str(folder), "-o", str(out))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("procmem: error:"), (
        r.stderr
    )
    assert list(out.parent.iterdir()) == []


@pytest.mark.slow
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
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("procmem: error:"), (
            r.stderr
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pcl"]


HRT1 = FIXTURES / "hrt1" / "task_1_4s"
HRT1_CAMERA = ("--fx", "574.0527954", "--fy", "574.0527954", "--cx", "319.5", "--cy", "239.5")
HRT1_FRAMES = len(list((HRT1 / "rgb").glob("*.jpg")))
HRT1_FLAGS = ("--color", "rgb/*.jpg", "--depth", "depth/*.png", "--depth-scale", "1000", *HRT1_CAMERA)


def test_hrt1_frames_import_as_a_demonstration_with_gravity_from_the_poses(tmp_path: Path) -> None:
    out = tmp_path / "task1.mcap"
    r = run(
        "frames",
        str(HRT1),
        *HRT1_FLAGS,
        "--fps",
        "10",
        "--pose",
        "pose/*.npz",
        "--task",
        "sort-toys",
        "-o",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    got = frames(out)
    start, *shown, end = got
    names = sorted(p.stem for p in (HRT1 / "rgb").glob("*.jpg"))
    assert (start.command, start.task, start.frame_seq) == ("start", "sort-toys", -1)
    assert (end.command, end.task, end.frame_seq) == ("end", "sort-toys", len(names) - 1)
    assert [f.seq for f in shown] == list(range(len(names)))
    assert [f.stamp_ns - shown[0].stamp_ns for f in shown] == [i * 100_000_000 for i in range(len(names))]
    assert start.stamp_ns < shown[0].stamp_ns and end.stamp_ns > shown[-1].stamp_ns
    for f, name in zip(shown, names, strict=True):
        colour, depth = frame_arrays(f)
        assert np.array_equal(colour, imread(HRT1 / "rgb" / f"{name}.jpg"))
        assert np.array_equal(depth, imread(HRT1 / "depth" / f"{name}.png", cv2.IMREAD_UNCHANGED))
        rotation = np.load(HRT1 / "pose" / f"{name}.npz")["RT_camera"][:3, :3]
        # the camera's gravity is the base's -z seen from the camera, and it points down the image
        assert np.allclose(rotation @ np.array(f.gravity), [0, 0, -1], atol=1e-6)
        assert f.gravity[1] > 0.9
        assert (f.depth_scale, f.fx, f.cy) == (1000.0, 574.0527954, 239.5)


def test_without_a_task_the_recording_is_a_cue(tmp_path: Path) -> None:
    out = tmp_path / "cue.mcap"
    r = run("frames", str(HRT1), *HRT1_FLAGS, "--fps", "30", "-o", str(out))
    assert r.returncode == 0, r.stderr
    reset, *shown = frames(out)
    assert (reset.command, reset.task, reset.frame_seq) == ("reset", HRT1.name, -1)  # the folder's name
    assert len(shown) == HRT1_FRAMES and all(f.gravity is None for f in shown)
    assert shown[1].stamp_ns - shown[0].stamp_ns == round(1e9 / 30)


@pytest.mark.slow
def test_metric_npy_depth_rgb_swapped_colour_and_camera_files(tmp_path: Path) -> None:
    """gqcnn's layout (float metres in .npy of shape (h, w, 1), an autolab .intr and .tf) and UCN's
    camera_params.json, made from the TUM frames."""
    folder = tmp_path / "clutter"
    folder.mkdir()
    depth_png = sorted((TUM / "depth").glob("*.png"))
    for i, (rgb, d) in enumerate(zip(sorted((TUM / "rgb").glob("*.png")), depth_png, strict=True)):
        for k in (i, i + 10):  # natural order: 0, 1, 10, 11 (plain text would put 10 before 2)
            cv2.imwrite(str(folder / f"color_{k}.png"), imread(rgb)[..., ::-1])
            metres = imread(d, cv2.IMREAD_UNCHANGED).astype(np.float32) / 5000
            np.save(folder / f"depth_{k}.npy", metres[..., None])
    (folder / "cam.intr").write_text(
        '{"_fx": 520.9, "_fy": 521.0, "_cx": 325.1, "_cy": 249.7, "_frame": "x"}'
    )
    (folder / "cam.tf").write_text("cam\nworld\n0.2 0.0 0.9\n1 0 0\n0 -1 0\n0 0 -1\n")
    out = tmp_path / "c.mcap"
    r = run(
        "frames", str(folder), "--color", "color_*.png", "--depth", "depth_*.npy", "--camera", "cam.intr",
        "--pose", "cam.tf", "--swap-rb", "--fps", "1", "-o", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    _, *shown = frames(out)
    assert len(shown) == 4 and all(f.gravity == [0.0, 0.0, 1.0] for f in shown)  # looking straight down
    assert (shown[0].fx, shown[0].cy, shown[0].depth_scale) == (520.9, 249.7, 1000.0)
    for f, d in zip(shown, depth_png + depth_png, strict=True):
        tum_units = imread(d, cv2.IMREAD_UNCHANGED).astype(np.int64)
        colour, depth = frame_arrays(f)
        # 5000 units per metre stored as mm: within half a millimetre, holes kept as holes
        assert np.abs(depth.astype(np.int64) * 5 - tum_units).max() <= 3 and np.array_equal(
            depth == 0, tum_units == 0
        )
    assert np.array_equal(frame_arrays(shown[0])[0], imread(str(sorted((TUM / "rgb").glob("*.png"))[0])))
    (folder / "camera_params.json").write_text(
        '{"fx": 520.9, "fy": 521.0, "x_offset": 325.1, "y_offset": 249.7}'
    )
    r = run(
        "frames", str(folder), "--color", "color_*.png", "--depth", "depth_*.npy", "--camera",
        "camera_params.json", "--fx", "500", "--gravity", "0,2,0", "--fps", "1", "--task", "t", "-o", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    start, first, *_ = frames(out)
    assert start.command == "start" and (first.fx, first.fy, first.cx) == (500.0, 521.0, 325.1)
    assert first.gravity == [0.0, 1.0, 0.0]


def hrt1_copy(tmp_path: Path, how: str) -> Path:
    folder = tmp_path / "hrt1"
    shutil.copytree(HRT1, folder)
    depth = sorted((folder / "depth").glob("*.png"))
    if how == "count":
        depth[-1].unlink()
    elif how == "unreadable":
        depth[1].write_bytes(b"not a png")
    elif how == "size":
        cv2.imwrite(str(depth[2]), imread(depth[2], cv2.IMREAD_UNCHANGED)[:240, :320])
    elif how == "8-bit depth":
        cv2.imwrite(str(depth[0]), np.zeros((480, 640), np.uint8))
    elif how == "pose":
        next((folder / "pose").glob("*.npz")).write_bytes(b"PK garbage")
    return folder


@pytest.mark.parametrize(
    ("how", "extra", "says"),
    [
        ("ok", ("--color", "colour/*.jpg"), "matches no file"),
        ("count", (), f"match {HRT1_FRAMES} colour but {HRT1_FRAMES - 1} depth files"),
        ("unreadable", (), "cannot be read as an image"),
        ("size", (), "colour 640x480 but depth 320x240"),
        ("8-bit depth", (), "must be 16-bit"),
        ("ok", ("--pose", "pose/0000[01]*.npz"), f"matches 2 files for {HRT1_FRAMES} frames"),
        ("pose", ("--pose", "pose/*.npz"), "cannot be read as a camera-to-world transform"),
        ("ok", ("--depth-scale", "0"), "must be positive"),
        ("ok", ("--fx", "-1"), "must be positive"),
        ("ok", ("--fps", "0"), "must be positive"),
    ],
)
@pytest.mark.slow
def test_bad_frames_input_is_one_line_and_leaves_no_file(
    tmp_path: Path, how: str, extra: tuple[str, ...], says: str
) -> None:
    folder = hrt1_copy(tmp_path, how)
    out = tmp_path / "out" / "x.mcap"
    out.parent.mkdir()
    r = run("frames", str(folder), *HRT1_FLAGS, "--fps", "10", *extra, "-o", str(out))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("procmem: error:"), (
        r.stderr
    )
    assert says in r.stderr, r.stderr
    assert list(out.parent.iterdir()) == []


@pytest.mark.slow
def test_integer_depth_needs_its_scale(tmp_path: Path) -> None:
    r = run(
        "frames",
        str(HRT1),
        "--color",
        "rgb/*.jpg",
        "--depth",
        "depth/*.png",
        *HRT1_CAMERA,
        "--fps",
        "10",
        "-o",
        str(tmp_path / "x.mcap"),
    )
    assert r.returncode == 2 and "give --depth-scale" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    r = run(
        "frames",
        str(HRT1),
        "--color",
        "rgb/*.jpg",
        "--depth",
        "depth/*.png",
        "--fps",
        "10",
        "-o",
        str(tmp_path / "x.mcap"),
    )
    assert r.returncode == 2 and "give --fx --fy --cx --cy or --camera" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []
