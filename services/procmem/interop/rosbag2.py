"""ROS 2 bags (MCAP storage) as procmem Frames, without a ROS install.

Two passes over the bag, records read in file order (chunked or not; a bag whose recorder was
killed is read up to its last complete record). The first decodes every message on the colour,
depth and camera-info topics with the definitions embedded in the bag, keeps only their header
stamps and counts what cannot be used; colour and depth are then paired by stamp (nearest first,
each used once, at most ``max_difference`` apart: ``importers.associate``). The second decodes the
paired images again and yields frames in colour-stamp order, holding only the images whose partner
has not been read yet. Frames take the colour image's stamp and frame id; intrinsics come from
the latest camera info stamped at or before the frame (the first one for earlier frames) or from
the caller. Gravity is left unknown (a bag's IMU is in another frame than the camera's).
"""

from __future__ import annotations

import bisect
import collections
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from procmem.errors import ConfigError, RecordingError
from procmem.interop import images, require, ros2
from procmem.recording.importers import associate, natural_key
from procmem.recording.reader import MAGIC
from procmem.wire.messages import Frame

IMAGE_TYPES = (ros2.IMAGE, ros2.COMPRESSED_IMAGE)
MAX_DIFFERENCE_S = 0.02
"""Default pairing tolerance: well under half the frame period of a 30 fps camera."""


@dataclass(frozen=True, slots=True)
class BagTopics:
    """Which topics hold what; ``camera_info`` None means intrinsics are given instead."""

    colour: str
    depth: str
    camera_info: str | None = None


@dataclass
class Report:
    """What an import read and what it left out, by kind, with the first reason of each kind."""

    frames: int = 0
    colour: int = 0
    depth: int = 0
    unpaired: collections.Counter[str] = field(default_factory=collections.Counter)
    dropped: collections.Counter[tuple[str, str, str]] = field(default_factory=collections.Counter)
    """(kind, topic, reason) -> count; damage of one topic counts under its first reason."""
    truncated_at: int | None = None
    max_difference_s: float = MAX_DIFFERENCE_S
    _first: dict[tuple[str, str], str] = field(default_factory=dict)

    def drop(self, kind: str, topic: str, reason: str) -> None:
        if kind != "unsupported":  # damage varies per message; what is unsupported does not
            reason = "first: " + self._first.setdefault((kind, topic), reason)
        self.dropped[(kind, topic, reason)] += 1

    def lines(self) -> list[str]:
        """One line per kind of loss (unpaired, unsupported, corrupt, mismatched, truncated)."""
        out = []
        if self.unpaired:
            parts = [f"{n} {what}" for what, n in sorted(self.unpaired.items())]
            out.append(f"unpaired: {', '.join(parts)} (no partner within {self.max_difference_s:g} s)")
        by_kind: dict[str, list[str]] = {}
        for (kind, topic, reason), n in sorted(self.dropped.items()):
            by_kind.setdefault(kind, []).append(f"{n} on {topic} ({reason})")
        out.extend(f"{kind}: {'; '.join(parts)}" for kind, parts in by_kind.items())
        if self.truncated_at is not None:
            out.append(
                f"truncated: the bag ends inside a record at byte {self.truncated_at} "
                "(its recorder did not finish); everything before it was read"
            )
        return out


def bag_files(path: Path) -> list[Path]:
    """The MCAP files of a bag: the file itself, or a rosbag2 folder's ``*.mcap`` in split order."""
    if path.is_dir():
        files = sorted(path.glob("*.mcap"), key=natural_key)  # bag_0, bag_1, ... bag_10
        if not files:
            sqlite = any(path.glob("*.db3"))
            raise ConfigError(
                "bag",
                str(path),
                "holds sqlite3 storage; convert it with 'ros2 bag convert' to mcap"
                if sqlite
                else "has no .mcap files",
            )
        return files
    if not path.is_file():
        raise ConfigError("bag", str(path), "no such file or folder")
    if path.suffix == ".db3":
        raise ConfigError("bag", str(path), "is sqlite3 storage; convert it with 'ros2 bag convert' to mcap")
    return [path]


def _records(files: list[Path], report: Report) -> Iterator[tuple[Any, Any, Any]]:
    """(schema, channel, message) of every message, in file order."""
    reader_mod = require("mcap.reader")
    exceptions = require("mcap.exceptions")
    for path in files:
        try:
            with open(path, "rb") as stream:
                if stream.read(len(MAGIC)) != MAGIC:
                    raise RecordingError(f"{path}: not an MCAP file")
                stream.seek(0)
                reader = reader_mod.NonSeekingReader(stream, validate_crcs=True)
                try:
                    yield from reader.iter_messages(log_time_order=False)
                except exceptions.EndOfFile:
                    report.truncated_at = stream.tell()
                except Exception as exc:  # CRC, decompression and record errors: a damaged file
                    raise RecordingError(
                        f"{path}: corrupt MCAP file near byte {stream.tell()} ({exc or type(exc).__name__})"
                    ) from None
        except OSError as exc:
            raise RecordingError(f"{path}: cannot read: {exc.strerror}") from None


@dataclass(slots=True)
class _Stamped:
    stamp_ns: int
    ordinal: int


class _Decoders:
    """One CDR decoder per channel, from the bag's own definitions; the type each topic carries."""

    def __init__(self) -> None:
        self._factory = require("mcap_ros2.decoder").DecoderFactory()
        self._by_channel: dict[int, Any] = {}
        self.types: dict[str, str] = {}

    def decode(self, schema: Any, channel: Any, data: bytes) -> Any:
        if channel.id not in self._by_channel:
            self.types[channel.topic] = schema.name if schema is not None else "(no schema)"
            try:
                self._by_channel[channel.id] = self._factory.decoder_for(channel.message_encoding, schema)
            except Exception as exc:  # a definition the parser rejects
                raise images.Unsupported(f"definition of {self.types[channel.topic]}: {exc}") from None
        decoder = self._by_channel[channel.id]
        if decoder is None:
            raise images.Unsupported(f"message encoding {channel.message_encoding or '(none)'}")
        return decoder(data)


def _check(role: str, type_name: str, msg: Any) -> None:
    """Reject what this importer does not read (Unsupported) or cannot (ValueError) before pairing."""
    wanted = {"colour": IMAGE_TYPES, "depth": (ros2.IMAGE,), "camera_info": (ros2.CAMERA_INFO,)}[role]
    if type_name not in wanted:
        raise images.Unsupported(f"type {type_name}")
    if type_name == ros2.COMPRESSED_IMAGE:
        images.codec_of(msg.format)
    elif type_name == ros2.IMAGE:
        allowed = images.COLOUR_ENCODINGS if role == "colour" else images.DEPTH_ENCODINGS
        if msg.encoding not in allowed:
            raise images.Unsupported(f"encoding {msg.encoding}")
        images.check_size(msg.encoding, int(msg.height), int(msg.width), int(msg.step), len(msg.data))


@dataclass
class _Index:
    colour: list[_Stamped] = field(default_factory=list)
    depth: list[_Stamped] = field(default_factory=list)
    infos: list[tuple[int, tuple[float, float, float, float], tuple[int, int]]] = field(default_factory=list)
    topics: dict[str, str] = field(default_factory=dict)
    """Every topic in the bag and its type (for error messages)."""


def _roles(topics: BagTopics) -> dict[str, str]:
    roles = {topics.colour: "colour", topics.depth: "depth"}
    if topics.camera_info is not None:
        roles[topics.camera_info] = "camera_info"
    if len(roles) < 2 + (topics.camera_info is not None):
        raise ConfigError("topics", topics, "colour, depth and camera info must be different topics")
    return roles


def _index(files: list[Path], topics: BagTopics, report: Report) -> _Index:
    roles = _roles(topics)
    decoders = _Decoders()
    index = _Index()
    ordinals: collections.Counter[str] = collections.Counter()
    for schema, channel, message in _records(files, report):
        index.topics.setdefault(channel.topic, schema.name if schema is not None else "(no schema)")
        role = roles.get(channel.topic)
        if role is None:
            continue
        ordinal = ordinals[channel.topic]
        ordinals[channel.topic] += 1
        try:
            msg = decoders.decode(schema, channel, message.data)
            _check(role, decoders.types[channel.topic], msg)
            stamp = ros2.stamp_ns(msg)
            if role == "camera_info":
                index.infos.append((stamp, ros2.intrinsics(msg), (int(msg.width), int(msg.height))))
            else:
                getattr(index, role).append(_Stamped(stamp, ordinal))
        except images.Unsupported as exc:
            report.drop("unsupported", channel.topic, exc.reason)
        except Exception as exc:  # the CDR decoder raises many types on damaged data
            report.drop("corrupt", channel.topic, _reason(exc))
    for topic, role in roles.items():
        if topic not in index.topics:
            wanted = (ros2.CAMERA_INFO,) if role == "camera_info" else IMAGE_TYPES
            found = [t for t, ty in sorted(index.topics.items()) if ty in wanted]
            raise ConfigError(
                f"{role} topic", topic, f"is not in the bag; it has {', '.join(found) or 'no such topics'}"
            )
    index.infos.sort(key=lambda info: info[0])
    return index


def _reason(exc: Exception) -> str:
    """The first line of a decoding failure, kept short."""
    return (str(exc).splitlines()[0] if str(exc) else type(exc).__name__)[:100]


class _Intrinsics:
    """Intrinsics for a frame stamp: fixed ones, or the latest camera info at or before it."""

    def __init__(self, infos: list[Any], fixed: tuple[float, float, float, float] | None) -> None:
        self.fixed, self.infos = fixed, infos
        self.stamps = [info[0] for info in infos]

    def at(
        self, stamp_ns: int, size: tuple[int, int], topic: str | None
    ) -> tuple[float, float, float, float]:
        if self.fixed is not None:
            return self.fixed
        if not self.infos:
            raise ConfigError("camera info", topic, "has no usable message (see the report above)")
        _, k, (w, h) = self.infos[max(0, bisect.bisect_right(self.stamps, stamp_ns) - 1)]
        if (w, h) != (0, 0) and (w, h) != size:
            raise ConfigError(
                "camera info", topic, f"is for {w}x{h} images but the frames are {size[0]}x{size[1]}"
            )
        return k


def read_bag(
    path: Path,
    topics: BagTopics,
    report: Report,
    *,
    intrinsics: tuple[float, float, float, float] | None = None,
    depth_scale: float = images.MM_PER_M,
    max_difference_s: float = MAX_DIFFERENCE_S,
) -> Iterator[Frame]:
    """Frames of a bag; what cannot be used is counted in ``report`` (``lines()`` says what)."""
    if (intrinsics is None) == (topics.camera_info is None):
        raise ConfigError("intrinsics", intrinsics, "give either a camera info topic or fx, fy, cx, cy")
    if not depth_scale > 0 or not max_difference_s >= 0:
        raise ConfigError("depth scale / max difference", (depth_scale, max_difference_s), "must be positive")
    report.max_difference_s = max_difference_s
    files = bag_files(path)
    index = _index(files, topics, report)
    report.colour, report.depth = len(index.colour), len(index.depth)
    pairs = associate(
        [(c.stamp_ns / 1e9,) for c in index.colour],
        [(d.stamp_ns / 1e9,) for d in index.depth],
        max_difference_s,
    )
    if len(pairs) < len(index.colour):
        report.unpaired["colour"] = len(index.colour) - len(pairs)
    if len(pairs) < len(index.depth):
        report.unpaired["depth"] = len(index.depth) - len(pairs)
    order = sorted(pairs, key=lambda p: (index.colour[p[0]].stamp_ns, index.colour[p[0]].ordinal))
    where = _Intrinsics(index.infos, intrinsics)
    yield from _frames(files, topics, report, index, order, where, depth_scale)


def _frames(
    files: list[Path],
    topics: BagTopics,
    report: Report,
    index: _Index,
    order: list[tuple[int, int]],
    where: _Intrinsics,
    depth_scale: float,
) -> Iterator[Frame]:
    """Second pass: decode the paired images and yield them in ``order``."""
    want_colour = {index.colour[i].ordinal: k for k, (i, _) in enumerate(order)}
    want_depth = {index.depth[j].ordinal: k for k, (_, j) in enumerate(order)}
    colour: dict[int, Any] = {}
    depth: dict[int, Any] = {}
    decoders = _Decoders()
    ordinals: collections.Counter[str] = collections.Counter()
    next_k, seq, size = 0, 0, None
    for schema, channel, message in _records(files, Report()):
        if channel.topic not in (topics.colour, topics.depth):
            continue
        ordinal = ordinals[channel.topic]
        ordinals[channel.topic] += 1
        is_colour = channel.topic == topics.colour
        k = (want_colour if is_colour else want_depth).get(ordinal)
        if k is None:
            continue
        try:
            msg = decoders.decode(schema, channel, message.data)
            if is_colour:
                colour[k] = _colour(decoders.types[channel.topic], msg)
            else:
                depth[k] = images.depth_from_raw(
                    msg.encoding,
                    int(msg.height),
                    int(msg.width),
                    int(msg.step),
                    bytes(msg.data),
                    bool(msg.is_bigendian),
                    depth_scale,
                )
        except images.Unsupported as exc:
            report.drop("unsupported", channel.topic, exc.reason)
            (colour if is_colour else depth)[k] = None
        except Exception as exc:  # damaged pixels (ValueError) or CDR
            report.drop("corrupt", channel.topic, _reason(exc))
            (colour if is_colour else depth)[k] = None
        while next_k < len(order) and next_k in colour and next_k in depth:
            c, d = colour.pop(next_k), depth.pop(next_k)
            next_k += 1
            if c is None or d is None:
                continue
            (enc, rgb, stamp, frame_id) = c
            if rgb.shape[:2] != d.shape or (size is not None and d.shape != size):
                report.drop(
                    "mismatched",
                    topics.colour,
                    f"colour {rgb.shape[1]}x{rgb.shape[0]}, depth {d.shape[1]}x{d.shape[0]}"
                    + (f", first frame {size[1]}x{size[0]}" if size is not None else ""),
                )
                continue
            size = d.shape
            fx, fy, cx, cy = where.at(stamp, (d.shape[1], d.shape[0]), topics.camera_info)
            yield Frame(
                seq=seq,
                stamp_ns=stamp,
                frame_id=frame_id or "camera",
                width=int(d.shape[1]),
                height=int(d.shape[0]),
                color_encoding=enc,
                color=rgb.tobytes(),
                depth=d.tobytes(),
                depth_scale=float(depth_scale),
                fx=fx,
                fy=fy,
                cx=cx,
                cy=cy,
                gravity=None,
            )
            seq += 1
            report.frames += 1


def _colour(type_name: str, msg: Any) -> tuple[str, np.ndarray, int, str]:
    """(encoding, H x W x 3 pixels, stamp, frame id) of a colour message."""
    if type_name == ros2.COMPRESSED_IMAGE:
        enc, pixels = "bgr8", images.colour_from_compressed(msg.format, bytes(msg.data))
    else:
        enc = msg.encoding
        pixels = images.colour_from_raw(enc, int(msg.height), int(msg.width), int(msg.step), bytes(msg.data))
    return enc, pixels, ros2.stamp_ns(msg), str(msg.header.frame_id)
