"""procmem messages as Foxglove messages: the "twin" channels Foxglove's panels can show.

Foxglove does not render procmem's msgpack channels, so every message that has a picture or a
text gets a twin in Foxglove's well-known schemas (protobuf, through foxglove-sdk's
``foxglove.messages``), under ``/procmem/<namespace>/``:

=====================  ==========================  ==============================================
twin topic             schema                      from
=====================  ==========================  ==============================================
``color``              foxglove.RawImage (rgb8)    Frame
``depth``              foxglove.RawImage (16UC1)   Frame (32FC1 metres if not in millimetres)
``calibration``        foxglove.CameraCalibration  Frame
``hypotheses``         foxglove.ImageAnnotations   Hypotheses: object boxes, hand box
``labels``             foxglove.ImageAnnotations   Observation: labels, acted-on object, action
``log``                foxglove.Log                Execution, TaskRecognition, ProcedureLearned,
                                                   DemoControl: one readable line each
``execution`` ...      JSON (its JSON Schema)      Execution, TaskRecognition, ProcedureLearned
=====================  ==========================  ==============================================

Timeline: every twin carries the capture stamp of the frame it describes, and is logged at that
frame's log time (when the frame was seen), so scrubbing in Foxglove shows a frame with its boxes,
labels and the executions it ended. A twin of something not tied to a seen frame is logged at
its own message's log time.
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from procmem.interop import images, require, ros2
from procmem.wire import keys, schema
from procmem.wire.messages import (
    DemoControl,
    Execution,
    Frame,
    Hypotheses,
    Observation,
    ProcedureLearned,
    TaskRecognition,
)

TIMELINE_FRAMES = 4096
"""Frames whose log times are remembered for placing later twins (minutes of video at 30 fps)."""
OBJECT_COLOUR = (0.0, 0.85, 1.0, 1.0)
HAND_COLOUR = (1.0, 0.55, 0.0, 1.0)
TARGET_COLOUR = (1.0, 0.9, 0.0, 1.0)
TEXT_COLOUR = (1.0, 1.0, 1.0, 1.0)
TEXT_BACKGROUND = (0.0, 0.0, 0.0, 0.6)
BOX_THICKNESS = 2.0
TARGET_THICKNESS = 4.0
FONT_SIZE = 12.0
JSON_TOPICS = (keys.EXECUTION, keys.TASK_RECOGNIZED, keys.PROCEDURE_LEARNED)


@dataclass(frozen=True, slots=True)
class TwinChannel:
    """A twin channel: its topic and schema, as an MCAP writer or the live server registers it."""

    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes


@dataclass(frozen=True, slots=True)
class Twin:
    """One twin message, ready to write or send."""

    channel: TwinChannel
    payload: bytes
    log_time_ns: int


def twin_prefix(namespace: str) -> str:
    return f"/{keys.ROOT}/{namespace}"


class Twins:
    """Makes the twins of a stream of procmem messages, in stream order (one per file or server)."""

    def __init__(self) -> None:
        self.fm = require("foxglove.messages")
        self._timeline: collections.OrderedDict[int, int] = collections.OrderedDict()
        self._channels: dict[tuple[str, str], TwinChannel] = {}
        fm = self.fm
        self._protobuf = {
            "color": fm.RawImage,
            "depth": fm.RawImage,
            "calibration": fm.CameraCalibration,
            "hypotheses": fm.ImageAnnotations,
            "labels": fm.ImageAnnotations,
            "log": fm.Log,
        }
        self._makers: dict[keys.Topic, Callable[[Any], list[tuple[str, Any]]]] = {
            keys.FRAME: self._frame,
            keys.HYPOTHESES: lambda h: [("hypotheses", self._hypotheses(h))],
            keys.OBSERVATION: lambda o: [("labels", self._labels(o))],
            keys.EXECUTION: lambda e: [("log", self._log("voting", e.stamp_ns, execution_line(e)))],
            keys.TASK_RECOGNIZED: lambda r: [("log", self._log("memory", r.stamp_ns, recognition_line(r)))],
            keys.PROCEDURE_LEARNED: lambda p: [("log", self._log("memory", p.stamp_ns, learned_line(p)))],
            keys.DEMO_CONTROL: lambda d: [("log", self._log("demonstrator", d.stamp_ns, mark_line(d)))],
        }

    def wants(self, topic: keys.Topic) -> bool:
        """Does a message of ``topic`` have twins (so it is worth decoding)?"""
        return topic in self._makers

    def of(self, key: str, msg: Any, log_time_ns: int) -> list[Twin]:
        """The twins of ``msg`` seen on ``key`` at ``log_time_ns`` (none for what has no picture).

        ``msg`` is the decoded message of the key's topic (the caller decoded it with that type).
        """
        topic = keys.topic_for_key(key)
        maker = self._makers.get(topic) if topic is not None else None
        if topic is None or maker is None or not isinstance(msg, topic.message):
            return []
        parts = key.split("/", 2)
        if isinstance(msg, Frame):
            self._timeline[msg.stamp_ns] = log_time_ns
            while len(self._timeline) > TIMELINE_FRAMES:
                self._timeline.popitem(last=False)
        stamp = getattr(msg, "stamp_ns", None)
        at = self._timeline.get(stamp, log_time_ns) if stamp is not None else log_time_ns
        prefix = twin_prefix(parts[1])
        out = [Twin(self._protobuf_channel(prefix, name), m.encode(), at) for name, m in maker(msg)]
        if topic in JSON_TOPICS:
            out.append(Twin(self._json_channel(prefix, topic), ros2.json_text(msg).encode(), at))
        return out

    def channels(self, namespace: str) -> list[TwinChannel]:
        """Every twin channel of a namespace (a live server advertises them before any data)."""
        prefix = twin_prefix(namespace)
        return [self._protobuf_channel(prefix, name) for name in self._protobuf] + [
            self._json_channel(prefix, topic) for topic in JSON_TOPICS
        ]

    def _protobuf_channel(self, prefix: str, name: str) -> TwinChannel:
        if (prefix, name) not in self._channels:
            s = self._protobuf[name].get_schema()
            self._channels[(prefix, name)] = TwinChannel(
                f"{prefix}/{name}", "protobuf", s.name, s.encoding, s.data
            )
        return self._channels[(prefix, name)]

    def _json_channel(self, prefix: str, topic: keys.Topic) -> TwinChannel:
        if (prefix, topic.suffix) not in self._channels:
            cls = topic.message
            self._channels[(prefix, topic.suffix)] = TwinChannel(
                f"{prefix}/{topic.suffix}",
                "json",
                f"{cls.SCHEMA}/{cls.MAJOR}",
                "jsonschema",
                schema.schema_text(cls).encode(),
            )
        return self._channels[(prefix, topic.suffix)]

    # -- the mapping ---------------------------------------------------------------------------

    def _time(self, stamp_ns: int) -> Any:
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        return self.fm.Timestamp(sec, nsec)

    def _colour(self, rgba: tuple[float, float, float, float]) -> Any:
        r, g, b, a = rgba
        return self.fm.Color(r=r, g=g, b=b, a=a)

    def _frame(self, f: Frame) -> list[tuple[str, Any]]:
        fm, t = self.fm, self._time(f.stamp_ns)
        enc, step, depth = images.depth_image(f)
        info = ros2.camera_info(f)
        common = {"timestamp": t, "frame_id": f.frame_id, "width": f.width, "height": f.height}
        return [
            ("color", fm.RawImage(**common, encoding="rgb8", step=3 * f.width, data=images.rgb8(f))),
            ("depth", fm.RawImage(**common, encoding=enc, step=step, data=depth)),
            (
                "calibration",
                fm.CameraCalibration(
                    **common,
                    distortion_model=info["distortion_model"],
                    D=info["d"],
                    K=info["k"],
                    R=info["r"],
                    P=info["p"],
                ),
            ),
        ]

    def _box(self, box: list[int], t: Any, rgba: tuple[float, float, float, float], thickness: float) -> Any:
        x, y, w, h = box
        fm = self.fm
        return fm.PointsAnnotation(
            timestamp=t,
            type=fm.PointsAnnotationType.LineLoop,
            points=[
                fm.Point2(x=float(px), y=float(py))
                for px, py in ((x, y), (x + w, y), (x + w, y + h), (x, y + h))
            ],
            outline_color=self._colour(rgba),
            thickness=thickness,
        )

    def _text(self, x: float, y: float, text: str, t: Any) -> Any:
        return self.fm.TextAnnotation(
            timestamp=t,
            position=self.fm.Point2(x=float(x), y=float(y)),
            text=text,
            font_size=FONT_SIZE,
            text_color=self._colour(TEXT_COLOUR),
            background_color=self._colour(TEXT_BACKGROUND),
        )

    def _hypotheses(self, h: Hypotheses) -> Any:
        t = self._time(h.stamp_ns)
        points = [self._box(o.box, t, OBJECT_COLOUR, BOX_THICKNESS) for o in h.objects]
        texts = []
        if h.hand is not None:
            points.append(self._box(h.hand.box, t, HAND_COLOUR, BOX_THICKNESS))
            texts.append(self._text(h.hand.box[0], h.hand.box[1] + h.hand.box[3], "hand", t))
        if h.status != "ok":
            texts.append(self._text(0, 0, h.status.replace("_", " "), t))
        return self.fm.ImageAnnotations(timestamp=t, points=points, texts=texts)

    def _labels(self, o: Observation) -> Any:
        t = self._time(o.stamp_ns)
        texts = [self._text(ob.box[0], ob.box[1], f"{ob.label} {ob.score:.2f}", t) for ob in o.objects]
        points = []
        acted = o.objects[o.target] if o.target is not None and o.target < len(o.objects) else None
        if acted is not None:
            points.append(self._box(acted.box, t, TARGET_COLOUR, TARGET_THICKNESS))
        texts.append(self._text(0, 0, f"hand: {action_text(o.action, acted.label if acted else None)}", t))
        return self.fm.ImageAnnotations(timestamp=t, points=points, texts=texts)

    def _log(self, name: str, stamp_ns: int, line: str) -> Any:
        return self.fm.Log(
            timestamp=self._time(stamp_ns), level=self.fm.LogLevel.Info, message=line, name=name
        )


def action_text(action: str, obj: str | None) -> str:
    return f"{action.replace('_', ' ')} {obj}" if obj else action.replace("_", " ")


def steps_text(steps: list[list[str]]) -> str:
    return " -> ".join(action_text(a, o) for o, a in steps) or "-"


def execution_line(e: Execution) -> str:
    seconds = (e.last_stamp_ns - e.first_stamp_ns) / 1e9
    return (
        f"execution {e.seq}: {action_text(e.action, e.object)} (frames {e.first_seq}-{e.last_seq}, "
        f"{seconds:.2f} s, vote {e.vote_share:.2f})"
    )


def recognition_line(r: TaskRecognition) -> str:
    best = r.candidates[0] if r.candidates else None
    score = f" (T={best.activation:.4f}, m={best.match:.3f})" if best else ""
    return (
        f"recognised {r.name or 'nothing'}{score} from {steps_text(r.cue)}; next: {steps_text(r.remaining)}"
    )


def learned_line(p: ProcedureLearned) -> str:
    n = p.demonstrations
    return f"learned {p.name}: {steps_text(p.sequence)} ({n} demonstration{'s' if n != 1 else ''})"


def mark_line(d: DemoControl) -> str:
    what = {"start": "demonstration starts", "end": "demonstration ends", "reset": "new task (cue reset)"}
    return f"{what[d.command]}: {d.task}"
