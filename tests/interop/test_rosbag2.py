"""ROS 2 in and out without ROS: real bags written with mcap-ros2-support, imported and exported."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from procmem.adapters.frames import frame_arrays
from procmem.recording.reader import open_recording
from procmem.wire import codec
from tests.conftest import ROOT, procmem_cmd
from tests.interop import bags

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds

CUE = ROOT / "recordings" / "cue" / "pour-bottle-cue2.mcap"
RAW = ("--color", bags.COLOUR, "--depth", bags.DEPTH, "--camera-info", bags.INFO)


def procmem(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(procmem_cmd(*args), capture_output=True, text=True, timeout=120)


def recorded(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with open_recording(path) as rec:
        for m in rec.messages():
            out.setdefault(m.key.split("/", 2)[2], []).append(codec.decode(m.payload, m.encoding))
    return out


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> bags.Bag:
    return bags.realsense_bag(tmp_path_factory.mktemp("bag") / "realsense.mcap")


def test_a_realsense_bag_imports_to_frames_with_the_original_pixels(bag: bags.Bag, tmp_path: Path) -> None:
    out = tmp_path / "frames.mcap"
    r = procmem("import", "rosbag2", str(bag.path), "-o", str(out), *RAW)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == f"{out}: {len(bag.colour)} frames from {bag.path} (a cue; 7 colour, 7 depth images)"
    assert lines[1:] == [
        "  unpaired: 1 colour, 1 depth (no partner within 0.02 s)",
        f"  corrupt: 1 on {bags.COLOUR} (first: 9 bytes cannot hold 160x120 rgb8 rows of step 480)",
        f"  unsupported: 1 on {bags.COLOUR} (encoding yuv422)",
    ]
    got = recorded(out)
    frames = got["frame"]
    assert [(m.command, m.task, m.frame_seq) for m in got["demo/control"]] == [("reset", "realsense", -1)]
    assert [f.seq for f in frames] == list(range(len(bag.colour)))
    for f, (stamp, rgb), depth in zip(frames, bag.colour, bag.depth, strict=True):
        colour, d = frame_arrays(f)
        assert f.stamp_ns == stamp and f.frame_id == "camera_color_optical_frame"
        assert f.color_encoding == "rgb8" and np.array_equal(colour, rgb)
        assert np.array_equal(d, depth) and f.depth_scale == 1000.0
        assert (f.fx, f.fy, f.cx, f.cy) == (bags.K[0], bags.K[4], bags.K[2], bags.K[5])


def test_compressed_colour_decodes_png_exactly_and_jpeg_as_opencv_does(bag: bags.Bag, tmp_path: Path) -> None:
    out = tmp_path / "compressed.mcap"
    flags = ("--fx", "150", "--fy", "151", "--cx", "80.5", "--cy", "60.5")
    r = procmem(
        "import",
        "rosbag2",
        str(bag.path),
        "-o",
        str(out),
        "--color",
        bags.COMPRESSED_COLOUR,
        "--depth",
        bags.DEPTH,
        *flags,
    )
    assert r.returncode == 0, r.stderr
    assert "unpaired: 1 depth" in r.stdout
    frames = recorded(out)["frame"]
    assert len(frames) == len(bag.compressed)
    for f, (stamp, fmt, data), (_, rgb) in zip(frames, bag.compressed, bag.colour, strict=True):
        colour, _ = frame_arrays(f)
        assert f.stamp_ns == stamp and f.color_encoding == "bgr8"
        decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        assert decoded is not None and np.array_equal(colour, decoded)
        if fmt == "png":
            assert np.array_equal(colour[..., ::-1], rgb)
        assert (f.fx, f.fy, f.cx, f.cy) == (150.0, 151.0, 80.5, 60.5)


def test_task_frames_the_bag_as_a_demonstration(bag: bags.Bag, tmp_path: Path) -> None:
    out = tmp_path / "demo.mcap"
    assert (
        procmem("import", "rosbag2", str(bag.path), "-o", str(out), *RAW, "--task", "pour-bottle").returncode
        == 0
    )
    got = recorded(out)
    marks, frames = got["demo/control"], got["frame"]
    assert [(m.command, m.task, m.frame_seq) for m in marks] == [
        ("start", "pour-bottle", -1),
        ("end", "pour-bottle", frames[-1].seq),
    ]


def test_export_ros2_then_import_gives_the_same_frames_back(tmp_path: Path) -> None:
    bag, back = tmp_path / "cue-ros2.mcap", tmp_path / "back.mcap"
    r = procmem("export", "ros2", str(CUE), "-o", str(bag))
    assert r.returncode == 0, r.stderr
    ns = "/procmem/default"
    r = procmem(
        "import", "rosbag2", str(bag), "-o", str(back),
        "--color", f"{ns}/color/image_raw", "--depth", f"{ns}/depth/image_raw", "--camera-info", f"{ns}/color/camera_info",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[1:] == []  # nothing left out
    original = recorded(CUE)["frame"]
    assert recorded(back)["frame"] == original


def test_the_exported_bag_follows_the_ros2_profile(tmp_path: Path) -> None:
    bag = tmp_path / "cue-ros2.mcap"
    assert procmem("export", "ros2", str(CUE), "-o", str(bag)).returncode == 0
    frames = recorded(CUE)["frame"]
    with open(bag, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert (
            reader.get_header().profile == "ros2" and summary is not None and summary.statistics is not None
        )
        types = {}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert qos[0]["reliability"] == 1 and qos[0]["durability"] == 2 and qos[0]["history"] == 1
            types[channel.topic] = schema.name
        assert types == {
            "/procmem/default/color/image_raw": "sensor_msgs/msg/Image",
            "/procmem/default/depth/image_raw": "sensor_msgs/msg/Image",
            "/procmem/default/color/camera_info": "sensor_msgs/msg/CameraInfo",
            "/procmem/default/depth/camera_info": "sensor_msgs/msg/CameraInfo",
            "/procmem/default/demo/control": "std_msgs/msg/String",
        }
        depth = [m for _, c, _, m in reader.iter_decoded_messages() if c.topic.endswith("depth/image_raw")]
    assert [(m.encoding, m.step, m.header.frame_id) for m in depth] == [
        ("16UC1", 2 * f.width, f.frame_id) for f in frames
    ]


def test_the_exported_bytes_decode_with_independently_written_definitions(tmp_path: Path) -> None:
    """procmem's vendored definitions and the ones a ROS bag embeds give the same wire format."""
    from mcap_ros2._dynamic import generate_dynamic

    bag = tmp_path / "cue-ros2.mcap"
    assert procmem("export", "ros2", str(CUE), "-o", str(bag)).returncode == 0
    decode = {
        "sensor_msgs/msg/Image": generate_dynamic("sensor_msgs/msg/Image", bags.IMAGE)[
            "sensor_msgs/msg/Image"
        ],
        "sensor_msgs/msg/CameraInfo": generate_dynamic("sensor_msgs/msg/CameraInfo", bags.CAMERA_INFO)[
            "sensor_msgs/msg/CameraInfo"
        ],
        "std_msgs/msg/String": generate_dynamic("std_msgs/msg/String", bags.STRING)["std_msgs/msg/String"],
    }
    frame = recorded(CUE)["frame"][0]
    with open(bag, "rb") as stream:
        reader = make_reader(stream)
        first: dict[str, Any] = {}
        for schema, channel, message in reader.iter_messages():
            assert schema is not None
            first.setdefault(channel.topic, decode[schema.name](message.data))
    colour, info = first["/procmem/default/color/image_raw"], first["/procmem/default/color/camera_info"]
    assert (colour.width, colour.height, colour.encoding, bytes(colour.data)) == (
        frame.width,
        frame.height,
        frame.color_encoding,
        frame.color,
    )
    assert colour.header.stamp.sec * 10**9 + colour.header.stamp.nanosec == frame.stamp_ns
    assert list(info.k) == [frame.fx, 0.0, frame.cx, 0.0, frame.fy, frame.cy, 0.0, 0.0, 1.0]
    mark = first["/procmem/default/demo/control"]
    assert mark.data.startswith('{"seq":0,') and '"schema":"DemoControl/1"' in mark.data


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--color", "/nope", "--depth", bags.DEPTH, "--camera-info", bags.INFO), "invalid colour topic '/nope': is not in the bag; it has /camera/aligned_depth_to_color/image_raw, /camera/color/image_raw, /camera/color/image_raw/compressed"),
        (("--color", bags.COLOUR, "--depth", bags.DEPTH), "give --camera-info TOPIC, or all of --fx --fy --cx --cy"),
        (("--color", bags.COLOUR, "--depth", bags.DEPTH, "--camera-info", bags.INFO, "--fx", "1"), "give --camera-info TOPIC, or all of --fx --fy --cx --cy"),
        (("--color", bags.COLOUR, "--depth", bags.COLOUR, "--camera-info", bags.INFO), "must be different topics"),
        (("--color", bags.DEPTH, "--depth", bags.COLOUR, "--camera-info", bags.INFO), "no frames (unsupported:"),
    ],
)  # fmt: skip
def test_bad_arguments_give_one_line_and_no_file(
    bag: bags.Bag, tmp_path: Path, args: tuple[str, ...], message: str
) -> None:
    out = tmp_path / "out.mcap"
    r = procmem("import", "rosbag2", str(bag.path), "-o", str(out), *args)
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.splitlines()) == 1 and message in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_damaged_bags_are_read_up_to_the_damage_or_refused(bag: bags.Bag, tmp_path: Path) -> None:
    data = bag.path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])  # a recorder killed mid-bag
    r = procmem("import", "rosbag2", str(cut), "-o", str(tmp_path / "cut-frames.mcap"), *RAW)
    assert r.returncode == 0, r.stderr
    n = len(recorded(tmp_path / "cut-frames.mcap")["frame"])
    assert 0 < n < len(bag.colour) and "truncated: the bag ends inside a record" in r.stdout
    flipped = tmp_path / "flipped.mcap"
    flipped.write_bytes(data[:4000] + bytes(b ^ 0xFF for b in data[4000:4100]) + data[4100:])
    r = procmem("import", "rosbag2", str(flipped), "-o", str(tmp_path / "x.mcap"), *RAW)
    assert r.returncode == 2 and "corrupt MCAP file" in r.stderr and len(r.stderr.splitlines()) == 1
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("hello")
    r = procmem("import", "rosbag2", str(not_mcap), "-o", str(tmp_path / "y.mcap"), *RAW)
    assert r.returncode == 2 and r.stderr.strip() == f"procmem: error: {not_mcap}: not an MCAP file"
    assert not (tmp_path / "x.mcap").exists() and not (tmp_path / "y.mcap").exists()


def test_a_rosbag2_folder_reads_its_split_files_in_order(bag: bags.Bag, tmp_path: Path) -> None:
    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / "bag_0.mcap").write_bytes(bag.path.read_bytes())
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    r = procmem("import", "rosbag2", str(folder), "-o", str(tmp_path / "f.mcap"), *RAW)
    assert r.returncode == 0 and len(recorded(tmp_path / "f.mcap")["frame"]) == len(bag.colour)
    sqlite = tmp_path / "old"
    sqlite.mkdir()
    (sqlite / "old_0.db3").write_bytes(b"SQLite format 3\0")
    r = procmem("import", "rosbag2", str(sqlite), "-o", str(tmp_path / "g.mcap"), *RAW)
    assert r.returncode == 2 and "convert it with 'ros2 bag convert' to mcap" in r.stderr
