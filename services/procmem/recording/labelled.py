"""Frames paired with their ground truth, read from sim recordings (for train and eval)."""

from __future__ import annotations

import glob
from collections.abc import Iterator
from pathlib import Path

from procmem.errors import RecordingError
from procmem.recording.reader import open_recording
from procmem.wire import codec, messages


def recording_paths(pattern: str) -> list[Path]:
    """The files matching a glob, sorted; RecordingError when there are none."""
    paths = sorted(Path(p) for p in glob.glob(pattern))
    if not paths:
        raise RecordingError(f"no recordings match {pattern!r}")
    return paths


def labelled_frames(path: Path) -> Iterator[tuple[messages.Frame, messages.GroundTruth]]:
    """(Frame, GroundTruth) of the same seq, in frame order; frames without truth are skipped."""
    frames: dict[int, messages.Frame] = {}
    truths: dict[int, messages.GroundTruth] = {}
    seen_truth = False
    with open_recording(path) as rec:
        for m in rec.messages(keys=["procmem/*/frame", "procmem/*/truth"]):
            msg = codec.decode(m.payload, m.encoding)
            if isinstance(msg, messages.Frame):
                frames[msg.seq] = msg
            elif isinstance(msg, messages.GroundTruth):
                truths[msg.seq] = msg
                seen_truth = True
            for seq in sorted(set(frames) & set(truths)):
                yield frames.pop(seq), truths.pop(seq)
    if not seen_truth:
        raise RecordingError(f"{path}: no ground truth (procmem/<ns>/truth); is it a sim recording?")
