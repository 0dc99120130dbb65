"""A procmem recording as a ROS 2 bag (MCAP, profile ``ros2``) that ``ros2 bag play`` and Rerun read.

Frames become ``sensor_msgs/msg/Image`` colour and depth with a ``sensor_msgs/msg/CameraInfo`` for
each, demonstration marks, executions, recognised tasks and learned procedures ``std_msgs/msg/String``, the
message as JSON. Every channel is CDR with its ``ros2msg`` definition and the
``offered_qos_profiles`` metadata the profile requires. Messages keep their log and publish times;
header stamps are capture stamps.
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from procmem.interop import require, ros2
from procmem.recording.reader import open_recording
from procmem.recording.writer import RecordingWriter, finished_output
from procmem.wire import codec, keys

PROFILE = "ros2"
JSON_TOPICS = (keys.DEMO_CONTROL, keys.EXECUTION, keys.TASK_RECOGNIZED, keys.PROCEDURE_LEARNED)
FRAME_TOPICS = {
    "color/image_raw": (ros2.IMAGE, ros2.colour_image),
    "color/camera_info": (ros2.CAMERA_INFO, ros2.camera_info),
    "depth/image_raw": (ros2.IMAGE, ros2.depth_image),
    "depth/camera_info": (ros2.CAMERA_INFO, ros2.camera_info),
}
"""ROS topic (under ``/procmem/<ns>/``) -> (type, Frame -> message); depth is registered to colour,
so both cameras share the intrinsics, as a RealSense driver's aligned depth does."""


@dataclass
class ExportStats:
    """What an export wrote per topic and which recorded keys it left out."""

    written: collections.Counter[str] = field(default_factory=collections.Counter)
    skipped: collections.Counter[str] = field(default_factory=collections.Counter)


def ros_name(key: str) -> str:
    """The ROS topic of a procmem key: a leading slash, and '-' (not allowed in ROS names) as '_'."""
    return "/" + key.replace("-", "_")


class Ros2Writer:
    """Typed ROS 2 channels on a RecordingWriter: CDR encoders from the vendored definitions."""

    def __init__(self, writer: RecordingWriter) -> None:
        self._writer = writer
        self._serialize = require("mcap_ros2._dynamic").serialize_dynamic
        self._encoders: dict[str, Callable[[Any], bytes]] = {}
        self._sequence: collections.Counter[str] = collections.Counter()

    def write(
        self, topic: str, type_name: str, msg: dict[str, Any], *, log_time_ns: int, publish_time_ns: int
    ) -> None:
        if type_name not in self._encoders:
            self._encoders[type_name] = self._serialize(type_name, ros2.definition(type_name))[type_name]
        channel_id = self._writer.channel(
            topic,
            message_encoding="cdr",
            schema_name=type_name,
            schema_encoding="ros2msg",
            schema_data=ros2.definition(type_name).encode(),
            metadata={"offered_qos_profiles": ros2.OFFERED_QOS_PROFILES},
        )
        self._writer.add(
            channel_id,
            self._encoders[type_name](msg),
            log_time_ns=log_time_ns,
            publish_time_ns=publish_time_ns,
            sequence=self._sequence[topic],
        )
        self._sequence[topic] += 1


def export_ros2(src: str | Path, out: str | Path) -> ExportStats:
    """Write ``src``'s frames and memory outputs to ``out`` as a ROS 2 bag; returns what it wrote."""
    stats = ExportStats()
    json_suffixes = {t.suffix for t in JSON_TOPICS}
    with open_recording(src) as rec, finished_output(out, profile=PROFILE) as writer:
        ros = Ros2Writer(writer)
        for m in rec.messages():
            topic = keys.topic_for_key(m.key)
            times = {"log_time_ns": m.log_time_ns, "publish_time_ns": m.publish_time_ns}
            if topic is keys.FRAME:
                frame = codec.decode(m.payload, m.encoding)
                base = ros_name(m.key.rsplit("/", 1)[0])
                for name, (type_name, convert) in FRAME_TOPICS.items():
                    ros.write(f"{base}/{name}", type_name, convert(frame), **times)
                    stats.written[f"{base}/{name}"] += 1
            elif topic is not None and topic.suffix in json_suffixes:
                text = ros2.json_text(codec.decode(m.payload, m.encoding))
                ros.write(ros_name(m.key), ros2.STRING, {"data": text}, **times)
                stats.written[ros_name(m.key)] += 1
            else:
                stats.skipped[m.key] += 1
    return stats
