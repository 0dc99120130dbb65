"""``procmem export foxglove``: the file decodes with mcap + foxglove-schemas-protobuf to the data."""

from __future__ import annotations

import json
import subprocess
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from mcap.reader import make_reader

from procmem.adapters.frames import frame_arrays
from procmem.recording.reader import open_recording
from procmem.wire import codec
from tests.conftest import ROOT, procmem_cmd
from tests.images import imread
from tests.interop.runs import pipeline_run

TWINS = "/procmem/default"
PROTOBUF: dict[str, Any] = {
    "foxglove.RawImage": RawImage,
    "foxglove.ImageAnnotations": ImageAnnotations,
    "foxglove.Log": Log,
    "foxglove.CameraCalibration": CameraCalibration,
}


def stamp(ts: Any) -> int:
    return ts.seconds * 10**9 + ts.nanos


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return pipeline_run(tmp_path_factory.mktemp("run") / "run.mcap")


@pytest.fixture(scope="module")
def exported(run: Path) -> Path:
    out = run.with_name("run-foxglove.mcap")
    r = subprocess.run(
        procmem_cmd("export", "foxglove", str(run), "-o", str(out)), capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"{out}: ")
    return out


def source(run: Path) -> dict[str, list[tuple[int, Any]]]:
    """(log time, message) per key suffix."""
    out: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    with open_recording(run) as rec:
        for m in rec.messages():
            out[m.key.split("/", 2)[2]].append((m.log_time_ns, codec.decode(m.payload, m.encoding)))
    return out


def twins(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """(log time, decoded message) per twin topic, decoded with Foxglove's protobuf classes or json."""
    out: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            assert schema is not None
            if channel.message_encoding == "protobuf":
                out[channel.topic].append((message.log_time, PROTOBUF[schema.name].FromString(message.data)))
            elif channel.message_encoding == "json":
                assert schema.encoding == "jsonschema"
                out[channel.topic].append((message.log_time, json.loads(message.data)))
    return out


@pytest.mark.slow
def test_images_equal_the_frames_and_boxes_the_hypotheses(run: Path, exported: Path) -> None:
    src, got = source(run), twins(exported)
    frames = src["frame"]
    assert len(got[f"{TWINS}/color"]) == len(got[f"{TWINS}/depth"]) == len(frames) > 100
    for (t, f), (tc, colour), (td, depth), (_, cal) in zip(
        frames, got[f"{TWINS}/color"], got[f"{TWINS}/depth"], got[f"{TWINS}/calibration"], strict=True
    ):
        bgr, d = frame_arrays(f)
        assert tc == td == t and stamp(colour.timestamp) == stamp(depth.timestamp) == f.stamp_ns
        assert (colour.encoding, colour.width, colour.height, colour.step) == (
            "rgb8",
            f.width,
            f.height,
            3 * f.width,
        )
        assert np.array_equal(np.frombuffer(colour.data, np.uint8).reshape(bgr.shape), bgr[..., ::-1])
        assert (depth.encoding, depth.step) == ("16UC1", 2 * f.width)
        assert np.array_equal(np.frombuffer(depth.data, "<u2").reshape(d.shape), d)
        assert list(cal.K) == [f.fx, 0, f.cx, 0, f.fy, f.cy, 0, 0, 1] and cal.frame_id == f.frame_id
    hypotheses = src["hypotheses"]
    assert len(got[f"{TWINS}/hypotheses"]) == len(hypotheses)
    boxes = 0
    for (th, h), (t, ann) in zip(hypotheses, got[f"{TWINS}/hypotheses"], strict=True):
        seen = max(tf for tf, f in frames if f.stamp_ns == h.stamp_ns and tf <= th)
        assert t == seen < th  # on the timeline of the frame it describes, not at its own log time
        expected = [o.box for o in h.objects] + ([h.hand.box] if h.hand is not None else [])
        loops = [[(p.x, p.y) for p in pts.points] for pts in ann.points]
        assert [[x0, y0, x1 - x0, y2 - y0] for (x0, y0), (x1, _), (_, y2), _ in loops] == expected
        assert all(pts.type == pts.LINE_LOOP and stamp(pts.timestamp) == h.stamp_ns for pts in ann.points)
        assert [t.text for t in ann.texts] == (["hand"] if h.hand is not None else [])
        boxes += len(expected)
    assert boxes > 100


def test_labels_name_the_recognised_objects_and_the_action(run: Path, exported: Path) -> None:
    observations, labels = source(run)["observation"], twins(exported)[f"{TWINS}/labels"]
    assert len(labels) == len(observations)
    for (_, o), (_, ann) in zip(observations, labels, strict=True):
        texts = [t.text for t in ann.texts]
        assert texts[:-1] == [f"{ob.label} {ob.score:.2f}" for ob in o.objects]
        assert texts[-1].startswith(f"hand: {o.action.replace('_', ' ')}")
        assert len(ann.points) == (o.target is not None)
    assert any(o.target is not None for _, o in observations)


def test_executions_tasks_and_procedures_are_readable(run: Path, exported: Path) -> None:
    src, got = source(run), twins(exported)
    for suffix in ("execution", "task/recognized", "procedure/learned"):
        assert src[suffix], suffix
        assert [j for _, j in got[f"{TWINS}/{suffix}"]] == [
            {**codec.to_dict(m), "schema": f"{type(m).SCHEMA}/{type(m).MAJOR}"} for _, m in src[suffix]
        ]
    lines = [log.message for _, log in got[f"{TWINS}/log"]]
    executions = [e for _, e in src["execution"]]
    assert [line for line in lines if line.startswith("execution ")] == [
        f"execution {e.seq}: {e.action.replace('_', ' ')} {e.object} (frames {e.first_seq}-{e.last_seq}, "
        f"{(e.last_stamp_ns - e.first_stamp_ns) / 1e9:.2f} s, vote {e.vote_share:.2f})"
        for e in executions
    ]
    recognised = [line for line in lines if line.startswith("recognised ")]
    assert len(recognised) == len(src["task/recognized"]) and all(
        "pour-bottle" in line for line in recognised
    )
    assert sum(line.startswith("learned pour-bottle: ") for line in lines) == 1
    assert sum(line.startswith(("demonstration", "new task")) for line in lines) == len(src["demo/control"])


def test_every_original_channel_and_message_is_kept_byte_for_byte(run: Path, exported: Path) -> None:
    with open(run, "rb") as a, open(exported, "rb") as b:
        ra, rb = make_reader(a), make_reader(b)
        sa, sb = ra.get_summary(), rb.get_summary()
        assert sa is not None and sb is not None
        chan = {c.topic: c for c in sb.channels.values()}
        for c in sa.channels.values():
            d = chan[c.topic]
            assert (d.message_encoding, d.metadata) == (c.message_encoding, c.metadata)
            s, t = sa.schemas[c.schema_id], sb.schemas[d.schema_id]
            assert (s.name, s.encoding, s.data) == (t.name, t.encoding, t.data)
        originals = {c.id: c.topic for c in sa.channels.values()}
        mine = [
            (originals[m.channel_id], m.log_time, m.publish_time, m.sequence, m.data)
            for _, _, m in ra.iter_messages()
        ]
        kept = [
            (c.topic, m.log_time, m.publish_time, m.sequence, m.data)
            for _, c, m in rb.iter_messages()
            if c.topic in originals.values()
        ]
    assert kept == mine
    with open_recording(exported) as rec:  # what replay reads: exactly the originals
        assert [m.payload for m in rec.messages()] == [m[4] for m in mine]


@pytest.mark.slow
def test_exporting_is_deterministic_and_an_exported_file_exports_the_same(exported: Path) -> None:
    again = exported.with_name("again.mcap")
    assert subprocess.run(procmem_cmd("export", "foxglove", str(exported), "-o", str(again))).returncode == 0
    assert again.read_bytes() == exported.read_bytes()


def test_bad_input_gives_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not mcap")
    r = subprocess.run(
        procmem_cmd("export", "foxglove", str(bad), "-o", str(tmp_path / "o.mcap")),
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr == f"procmem: error: {bad}: not an MCAP file\n"
    assert not (tmp_path / "o.mcap").exists()


def strings(node: Any) -> list[str]:
    if isinstance(node, dict):
        return [s for k, v in node.items() for s in [k, *strings(v)]]
    if isinstance(node, list):
        return [s for v in node for s in strings(v)]
    return [node] if isinstance(node, str) else []


def test_the_docs_layout_is_generated_and_shows_only_exported_topics(exported: Path, tmp_path: Path) -> None:
    out = tmp_path / "layout.json"
    assert subprocess.run(procmem_cmd("export", "layout", "-o", str(out))).returncode == 0
    text = out.read_text()
    assert text == (ROOT / "docs" / "foxglove-layout.json").read_text()
    shown = {s for s in strings(json.loads(text)) if s.startswith("/procmem/")}
    with open(exported, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    assert shown <= {c.topic for c in summary.channels.values()}
    assert {f"{TWINS}/color", f"{TWINS}/depth", f"{TWINS}/hypotheses", f"{TWINS}/log"} <= shown


@pytest.mark.slow
def test_the_readme_picture_is_drawn_from_an_exported_file() -> None:
    from tests.interop.picture import readme_picture

    committed = imread(ROOT / "docs" / "foxglove-view.png", cv2.IMREAD_COLOR)
    drawn = readme_picture()
    assert drawn.shape == committed.shape
    # Identical with this OpenCV; another version may anti-alias its text a little differently.
    assert np.abs(drawn.astype(int) - committed.astype(int)).mean() < 1.0
