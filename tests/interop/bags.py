"""RealSense-like ROS 2 bags written with mcap-ros2-support, with definitions written out here.

The definitions below are the ROS 2 interfaces as a bag recorded by rosbag2 embeds them (with
comments), typed independently of procmem's vendored copies so that the tests check one against
the other. Pixels come from the real TUM frames in tests/fixtures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from mcap_ros2.writer import Writer

from tests.conftest import FIXTURES
from tests.images import imread

SEP = "=" * 80
TIME = "MSG: builtin_interfaces/Time\n# seconds and nanoseconds since the epoch\nint32 sec\nuint32 nanosec\n"
HEADER = (
    f"MSG: std_msgs/Header\n# stamp and frame\nbuiltin_interfaces/Time stamp\nstring frame_id\n{SEP}\n{TIME}"
)
IMAGE = (
    "# an uncompressed image\nstd_msgs/Header header\nuint32 height  # rows\nuint32 width\n"
    "string encoding\nuint8 is_bigendian\nuint32 step  # row length in bytes\nuint8[] data\n"
    f"{SEP}\n{HEADER}"
)
COMPRESSED = f"std_msgs/Header header\nstring format  # e.g. jpeg\nuint8[] data\n{SEP}\n{HEADER}"
CAMERA_INFO = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\n"
    "float64[9] k  # 3x3 row-major\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\n"
    "RegionOfInterest roi\n"
    f"{SEP}\n{HEADER}{SEP}\nMSG: sensor_msgs/RegionOfInterest\n"
    "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"
)
STRING = "string data\n"

COLOUR = "/camera/color/image_raw"
COMPRESSED_COLOUR = "/camera/color/image_raw/compressed"
DEPTH = "/camera/aligned_depth_to_color/image_raw"
INFO = "/camera/color/camera_info"
IMU = "/camera/imu"
T0 = 1_700_000_000_000_000_000
PERIOD_NS = 33_333_333
DEPTH_LAG_NS = 2_000_000
W, H = 160, 120
CHUNK_SIZE = 64 * 1024
"""Small chunks, so that a bag cut short still holds complete ones (rosbag2 writes ~1 MiB ones)."""
K = [150.0, 0.0, 80.5, 0.0, 151.0, 60.5, 0.0, 0.0, 1.0]


def header(stamp_ns: int, frame_id: str) -> dict:
    return {"stamp": {"sec": stamp_ns // 10**9, "nanosec": stamp_ns % 10**9}, "frame_id": frame_id}


def image(
    stamp_ns: int, encoding: str, pixels: np.ndarray, frame_id: str = "camera_color_optical_frame"
) -> dict:
    h, w = pixels.shape[:2]
    data = pixels.tobytes()
    return {
        "header": header(stamp_ns, frame_id),
        "height": h,
        "width": w,
        "encoding": encoding,
        "is_bigendian": 0,
        "step": len(data) // h,
        "data": data,
    }


def camera_info(stamp_ns: int) -> dict:
    return {
        "header": header(stamp_ns, "camera_color_optical_frame"),
        "height": H,
        "width": W,
        "distortion_model": "plumb_bob",
        "d": [0.0] * 5,
        "k": K,
        "r": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "p": [K[0], 0.0, K[2], 0.0, 0.0, K[4], K[5], 0.0, 0.0, 0.0, 1.0, 0.0],
        "binning_x": 0,
        "binning_y": 0,
        "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
    }


def tum_pixels() -> tuple[np.ndarray, np.ndarray]:
    """One real TUM frame at W x H: RGB uint8 and depth uint16 (its 1/5000 m values as mm-ish)."""
    bgr = imread(str(next((FIXTURES / "tum" / "rgb").glob("*.png"))), cv2.IMREAD_COLOR)
    depth = imread(str(next((FIXTURES / "tum" / "depth").glob("*.png"))), cv2.IMREAD_UNCHANGED)
    rgb = cv2.cvtColor(cv2.resize(bgr, (W, H), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)
    return rgb, cv2.resize(depth, (W, H), interpolation=cv2.INTER_NEAREST)


@dataclass
class Bag:
    """What a written bag holds, to compare an import with."""

    path: Path
    colour: list[tuple[int, np.ndarray]] = field(default_factory=list)
    """(stamp, RGB pixels) of the good colour frames that have a depth partner."""
    depth: list[np.ndarray] = field(default_factory=list)
    compressed: list[tuple[int, str, bytes]] = field(default_factory=list)
    """(stamp, format, encoded bytes) on the compressed topic."""


def realsense_bag(path: Path, frames: int = 6) -> Bag:
    """A bag like a RealSense driver's: rgb8 colour, aligned 16UC1 depth 2 ms later, a camera info,
    jpeg and png compressed colour, an IMU topic to skip, and the faults a real bag has: a colour
    frame without depth, a depth frame without colour, a truncated image (corrupt) and one in an
    unsupported encoding."""
    rgb0, depth0 = tum_pixels()
    bag = Bag(path)
    with open(path, "wb") as stream:
        w = Writer(stream, chunk_size=CHUNK_SIZE)
        image_schema = w.register_msgdef("sensor_msgs/msg/Image", IMAGE)
        compressed_schema = w.register_msgdef("sensor_msgs/msg/CompressedImage", COMPRESSED)
        info_schema = w.register_msgdef("sensor_msgs/msg/CameraInfo", CAMERA_INFO)
        imu_schema = w.register_msgdef("std_msgs/msg/String", STRING)
        w.write_message(INFO, info_schema, camera_info(T0), log_time=T0)
        for i in range(frames):
            t = T0 + i * PERIOD_NS
            rgb = np.roll(rgb0, 7 * i, axis=1)
            depth = np.roll(depth0, 7 * i, axis=1)
            w.write_message(COLOUR, image_schema, image(t, "rgb8", rgb), log_time=t + 1000)
            w.write_message(DEPTH, image_schema, image(t + DEPTH_LAG_NS, "16UC1", depth), log_time=t + 2000)
            bag.colour.append((t, rgb))
            bag.depth.append(depth)
            fmt, ext = ("png", ".png") if i % 2 == 0 else ("rgb8; jpeg compressed bgr8", ".jpg")
            ok, data = cv2.imencode(ext, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
            assert ok
            msg = {"header": header(t, "camera_color_optical_frame"), "format": fmt, "data": data.tobytes()}
            w.write_message(COMPRESSED_COLOUR, compressed_schema, msg, log_time=t + 1500)
            bag.compressed.append((t, fmt, data.tobytes()))
            w.write_message(IMU, imu_schema, {"data": f"imu {i}"}, log_time=t + 3000)
        end = T0 + frames * PERIOD_NS
        lonely = np.zeros((H, W, 3), np.uint8)
        w.write_message(COLOUR, image_schema, image(end + 10**9, "rgb8", lonely), log_time=end + 10**9)
        w.write_message(
            DEPTH, image_schema, image(end + 2 * 10**9, "16UC1", depth0), log_time=end + 2 * 10**9
        )
        short = image(end + 3 * 10**9, "rgb8", lonely) | {"data": b"cut short"}
        w.write_message(COLOUR, image_schema, short, log_time=end + 3 * 10**9)
        yuv = image(end + 4 * 10**9, "yuv422", np.zeros((H, W, 2), np.uint8))
        w.write_message(COLOUR, image_schema, yuv, log_time=end + 4 * 10**9)
        w.finish()
    return bag
