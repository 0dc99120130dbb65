"""ROS 2 messages without ROS: the vendored definitions and Frame <-> sensor_msgs mapping.

Messages are plain dicts in the shape mcap-ros2-support encodes and decodes (decoded ones are
objects with the same attribute names, so readers use ``getattr``). Definitions are the ``.msg``
files in ``msg/`` (see its README for their origin and licence), concatenated the way rosbag2
embeds them in a bag's schema records. Topic names follow the RealSense driver's layout under
``/procmem/<namespace>/``.
"""

from __future__ import annotations

import functools
import json
import re
from importlib import resources
from typing import Any

import yaml

from procmem.interop import images
from procmem.wire import codec
from procmem.wire.messages import Frame

SEPARATOR = "=" * 80
_BUILTIN = frozenset(
    ("bool", "byte", "char", "float32", "float64", "string", "wstring")
    + tuple(f"{sign}int{bits}" for sign in ("", "u") for bits in (8, 16, 32, 64))
)
_FIELD = re.compile(r"^\s*([A-Za-z0-9_/]+)(?:<=\d+)?(?:\[[^\]]*\])?\s+\w+")

IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
STRING = "std_msgs/msg/String"

QOS_PROFILE: list[dict[str, Any]] = [
    {
        "history": 1,
        "depth": 10,
        "reliability": 1,
        "durability": 2,
        "deadline": {"sec": 0, "nsec": 0},
        "lifespan": {"sec": 0, "nsec": 0},
        "liveliness": 1,
        "liveliness_lease_duration": {"sec": 0, "nsec": 0},
        "avoid_ros_namespace_conventions": False,
    }
]
"""What the exported topics offer: keep last 10, reliable, volatile, automatic liveliness, default
durations. Numeric policies are the form rosbag2 reads from any bag (its YAML for metadata < 9)."""
OFFERED_QOS_PROFILES = yaml.safe_dump(QOS_PROFILE, sort_keys=False)
"""The ``offered_qos_profiles`` channel metadata the ROS 2 MCAP profile requires."""


def _msg_file(type_name: str) -> str:
    pkg, _, name = type_name.partition("/msg/")
    return resources.files("procmem.interop").joinpath("msg", pkg, "msg", f"{name}.msg").read_text()


def _dependencies(pkg: str, text: str) -> list[str]:
    """Full names of the message types the fields of one definition use."""
    out = []
    for line in text.splitlines():
        m = _FIELD.match(line.split("#", 1)[0])
        if m is None or m.group(1) in _BUILTIN:
            continue
        ref = m.group(1)
        pkg_name, _, name = ref.rpartition("/")
        out.append(f"{pkg_name or pkg}/msg/{name}")
    return out


@functools.cache
def definition(type_name: str) -> str:
    """``type_name``'s definition followed by those it depends on (each once, depth first),
    separated by 80 ``=`` and headed ``MSG: pkg/Name``, as rosbag2 writes schema data."""
    seen: list[str] = []

    def visit(name: str) -> None:
        if name in seen:
            return
        seen.append(name)
        for dep in _dependencies(name.split("/")[0], _msg_file(name)):
            visit(dep)

    visit(type_name)
    parts = [_msg_file(type_name).strip()]
    for name in seen[1:]:
        pkg, _, short = name.partition("/msg/")
        parts.append(f"{SEPARATOR}\nMSG: {pkg}/{short}\n{_msg_file(name).strip()}")
    return "\n".join(parts) + "\n"


# -- procmem -> ROS 2 -------------------------------------------------------------------------


def header(stamp_ns: int, frame_id: str) -> dict[str, Any]:
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id}


def colour_image(frame: Frame) -> dict[str, Any]:
    """The frame's colour as it is (rgb8 or bgr8)."""
    return {
        "header": header(frame.stamp_ns, frame.frame_id),
        "height": frame.height,
        "width": frame.width,
        "encoding": frame.color_encoding,
        "is_bigendian": 0,
        "step": 3 * frame.width,
        "data": frame.color,
    }


def depth_image(frame: Frame) -> dict[str, Any]:
    """The frame's depth: 16UC1 millimetres when it is in millimetres, else 32FC1 metres."""
    encoding, step, data = images.depth_image(frame)
    return {
        "header": header(frame.stamp_ns, frame.frame_id),
        "height": frame.height,
        "width": frame.width,
        "encoding": encoding,
        "is_bigendian": 0,
        "step": step,
        "data": data,
    }


def camera_info(frame: Frame) -> dict[str, Any]:
    """Pinhole intrinsics of a registered (rectified) frame: no distortion, identity rectification."""
    fx, fy, cx, cy = frame.fx, frame.fy, frame.cx, frame.cy
    return {
        "header": header(frame.stamp_ns, frame.frame_id),
        "height": frame.height,
        "width": frame.width,
        "distortion_model": "plumb_bob",
        "d": [0.0] * 5,
        "k": [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        "r": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "p": [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        "binning_x": 0,
        "binning_y": 0,
        "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
    }


def json_text(msg: Any) -> str:
    """A message as JSON, the map it is packed as with its ``schema`` (for String and JSON channels)."""
    cls = type(msg)
    return json.dumps({**codec.to_dict(msg), "schema": f"{cls.SCHEMA}/{cls.MAJOR}"}, separators=(",", ":"))


# -- ROS 2 -> procmem -------------------------------------------------------------------------


def stamp_ns(msg: Any) -> int:
    """Header stamp of a decoded message, epoch nanoseconds."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def intrinsics(info: Any) -> tuple[float, float, float, float]:
    """(fx, fy, cx, cy) of a decoded CameraInfo (from its K matrix)."""
    k = list(info.k)
    if len(k) != 9 or not (k[0] > 0 and k[4] > 0):
        raise images.Unsupported("camera info without intrinsics (K has no positive focal length)")
    return float(k[0]), float(k[4]), float(k[2]), float(k[5])
