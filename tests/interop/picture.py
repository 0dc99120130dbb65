"""The README's Foxglove picture: an exported file's twins drawn as the layout's panels would.

The Foxglove app cannot run here, so this draws what its panels show from the twins alone,
decoded with foxglove-schemas-protobuf: the colour image with the hypotheses and labels
annotations of the same stamp, the depth image scaled like the layout's depth panel, the log
lines up to that moment and the latest recognised task. Regenerate ``docs/foxglove-view.png``::

    python -m tests.interop.picture docs/foxglove-view.png
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from mcap.reader import make_reader

from procmem.interop.layout import DEPTH_RANGE_MM
from tests.conftest import procmem_cmd
from tests.interop.runs import pipeline_run

T = "/procmem/default"
SCALE = 2
"""The colour panel shows the image at twice its size, as a screen would."""
PANEL_W = 320
TITLE_H = 24
LINE_H = 17
CHAR_W = 7
"""Approximate width of a character of the text font, pixels."""
LOG_LINES = 8
LOG_H = TITLE_H + 24 + LINE_H * LOG_LINES
BACKGROUND = (38, 33, 30)
TITLE = (64, 56, 50)
TEXT = (235, 235, 235)
FONT = cv2.FONT_HERSHEY_SIMPLEX


def read_twins(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """(log time, decoded message) per twin topic, in log-time order."""
    decoders: dict[str, Any] = {
        "foxglove.RawImage": RawImage,
        "foxglove.ImageAnnotations": ImageAnnotations,
        "foxglove.Log": Log,
    }
    out: dict[str, list[tuple[int, Any]]] = {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            if schema is None or not channel.topic.startswith(T):
                continue
            if schema.name in decoders:
                msg = decoders[schema.name].FromString(message.data)
                out.setdefault(channel.topic, []).append((message.log_time, msg))
            elif channel.message_encoding == "json":
                out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return out


def _bgr(c: Any) -> tuple[int, int, int]:
    return (int(c.b * 255), int(c.g * 255), int(c.r * 255))


def _panel(canvas: np.ndarray, x: int, y: int, w: int, h: int, title: str) -> None:
    cv2.rectangle(canvas, (x, y), (x + w - 1, y + TITLE_H - 1), TITLE, -1)
    cv2.putText(canvas, title, (x + 8, y + 17), FONT, 0.48, TEXT, 1, cv2.LINE_AA)
    cv2.rectangle(canvas, (x, y), (x + w - 1, y + h - 1), (20, 20, 20), 1)


def _annotate(img: np.ndarray, ann: Any) -> None:
    for pts in ann.points:
        poly = np.array([[p.x * SCALE, p.y * SCALE] for p in pts.points], np.int32)
        cv2.polylines(img, [poly], True, _bgr(pts.outline_color), max(1, int(pts.thickness)), cv2.LINE_AA)
    for t in ann.texts:
        x, y = int(t.position.x * SCALE), int(t.position.y * SCALE)
        (tw, th), _ = cv2.getTextSize(t.text, FONT, 0.5, 1)
        y = max(y, th + 4)
        cv2.rectangle(img, (x, y - th - 4), (x + tw + 4, y + 2), (0, 0, 0), -1)
        cv2.putText(img, t.text, (x + 2, y - 2), FONT, 0.5, _bgr(t.text_color), 1, cv2.LINE_AA)


def _text(canvas: np.ndarray, lines: list[str], x: int, y: int) -> None:
    for i, line in enumerate(lines):
        cv2.putText(canvas, line, (x + 8, y + TITLE_H + 16 + LINE_H * i), FONT, 0.42, TEXT, 1, cv2.LINE_AA)


def render(path: Path, at_ns: int) -> np.ndarray:
    """What the layout shows at log time ``at_ns`` of an exported file (BGR): the last frame by then
    with the annotations logged with it (twins are on their frame's timeline), depth and the
    latest recognised task beside it, the log below."""
    twins = read_twins(path)
    shown, colour = [(t, m) for t, m in twins[f"{T}/color"] if t <= at_ns][-1]
    depth = next(m for t, m in twins[f"{T}/depth"] if t == shown)
    w, h = colour.width * SCALE, colour.height * SCALE
    dh = PANEL_W * depth.height // depth.width
    top = h + TITLE_H
    canvas = np.full((top + LOG_H, w + PANEL_W, 3), BACKGROUND, np.uint8)
    rgb = np.frombuffer(colour.data, np.uint8).reshape(colour.height, colour.width, 3)
    img = cv2.resize(np.ascontiguousarray(rgb[..., ::-1]), (w, h), interpolation=cv2.INTER_NEAREST)
    for topic in (f"{T}/hypotheses", f"{T}/labels"):
        for t, ann in twins.get(topic, []):
            if t == shown:
                _annotate(img, ann)
    canvas[TITLE_H:top, :w] = img
    _panel(canvas, 0, 0, w, top, "colour, hypotheses and labels")
    d = np.frombuffer(depth.data, "<u2").reshape(depth.height, depth.width).astype(np.float32)
    lo, hi = DEPTH_RANGE_MM
    grey = np.clip((d - lo) / (hi - lo) * 255, 0, 255).astype(np.uint8)
    canvas[TITLE_H : TITLE_H + dh, w:] = cv2.cvtColor(cv2.resize(grey, (PANEL_W, dh)), cv2.COLOR_GRAY2BGR)
    _panel(canvas, w, 0, PANEL_W, dh + TITLE_H, "depth")
    tasks = [m for t, m in twins.get(f"{T}/task/recognized", []) if t <= at_ns]
    if tasks:
        task, wrap = tasks[-1], textwrap.TextWrapper(width=PANEL_W // CHAR_W, subsequent_indent="  ")
        best = task["candidates"][0]
        rows = [
            f"name: {task['name']}",
            f"activation T: {best['activation']:.4f}",
            f"match m: {best['match']:.3f}",
            "cue: " + ", ".join(f"{a.replace('_', ' ')} {o}" for o, a in task["cue"]),
            "remaining: " + ", ".join(f"{a.replace('_', ' ')} {o}" for o, a in task["remaining"]),
        ]
        _text(canvas, [line for r in rows for line in wrap.wrap(r)], w, dh + TITLE_H)
    _panel(canvas, w, dh + TITLE_H, PANEL_W, top - dh - TITLE_H, "recognised task")
    wrap = textwrap.TextWrapper(width=(w + PANEL_W) // CHAR_W, subsequent_indent="    ")
    lines = [line for t, m in twins[f"{T}/log"] if t <= at_ns for line in wrap.wrap(m.message)]
    _text(canvas, lines[-LOG_LINES:], 0, top)
    _panel(canvas, 0, top, w + PANEL_W, LOG_H, "executions and tasks")
    return canvas


def readme_picture() -> np.ndarray:
    """A pipeline run (a pour-bottle demonstration, then a cue) exported with ``procmem export
    foxglove`` and drawn at the frame that completed the cue's last recognised execution."""
    with tempfile.TemporaryDirectory() as tmp:
        run = pipeline_run(Path(tmp) / "run.mcap")
        out = Path(tmp) / "run-foxglove.mcap"
        subprocess.run(
            procmem_cmd("export", "foxglove", str(run), "-o", str(out)), check=True, capture_output=True
        )
        return render(out, read_twins(out)[f"{T}/task/recognized"][-1][0])


if __name__ == "__main__":
    cv2.imwrite(sys.argv[1], readme_picture())
