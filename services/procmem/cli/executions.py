"""``procmem executions``: the voted executions of any recording, ground truth or not.

Examples::

    procmem executions task2.mcap --model toy.npz
    procmem executions task2.mcap --model toy.npz --json
    procmem executions task2.mcap --model toy.npz --contact-sheet docs/real-run.png

The recording's frames and marks go through the segmentation, recognition and voting services
in one process, in the recording's order, exactly as the five processes would take them; the
open execution at the end is closed as the next recording's first mark would close it. Printed:
one line per execution (object:action, first and last frame seq, seconds from the first frame,
frames, vote share), then the sequence on one line; ``--json`` prints the Execution messages.
``--contact-sheet PNG`` (or ``.jpg``) draws 12 frames spread evenly over the recording with what perception saw (table
inliers green, objects yellow with their labels, the hand magenta with its action and the
acted-on object) and the execution each frame was voted into.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

SHEET_FRAMES = 12
SHEET_COLUMNS = 4
SHEET_WIDTH = 400
"""Pixels per contact-sheet cell."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "executions",
        help="the voted executions of a recording (object, action, first and last frame)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("recording", type=Path, metavar="RECORDING", help="an MCAP recording with frames")
    p.add_argument("--model", metavar="NPZ", help="perception model (default: the bundled one)")
    p.add_argument(
        "--skin",
        default="rule",
        metavar="rule|histogram|NPZ",
        help="skin detector: rule (default), histogram (the bundled skin model: real cameras) or a model file",
    )
    p.add_argument("--json", action="store_true", help="print the Execution messages as JSON")
    p.add_argument("--contact-sheet", type=Path, metavar="PNG", help="write an overlay contact sheet")
    p.set_defaults(func=run)


def perception_services(model: str | None, skin: str = "rule") -> list[Any]:
    """Fresh segmentation, recognition and voting services, as the processes run them."""
    from procmem.persistence.models import DEFAULT_MODEL, load_model
    from procmem.services.recognition import RecognitionService
    from procmem.services.segmentation import SegmentationService, skin_detector
    from procmem.services.voting import VotingService

    segmentation = SegmentationService(skin=skin_detector(skin))
    return [segmentation, RecognitionService(load_model(model or DEFAULT_MODEL)), VotingService()]


def run_recording(
    path: Path, services: list[Any], keep: set[int] | None = None
) -> tuple[list[Any], dict[int, Any], int]:
    """(Execution messages, {seq: (frame, hypotheses, observation)} for the seqs in ``keep``,
    the first frame's stamp)."""
    from procmem.errors import RecordingError
    from procmem.recording.reader import open_recording
    from procmem.services.pipeline import InProcessPipeline, Published
    from procmem.wire import keys, messages

    pipeline = InProcessPipeline(services)
    out: list[Any] = []
    seen: dict[int, Any] = {}
    frames, start_ns = 0, 0
    wanted = {keys.FRAME.suffix, keys.DEMO_CONTROL.suffix}
    with open_recording(path) as rec:
        for m in rec.messages():
            suffix = m.key.split("/", 2)[2] if m.key.count("/") >= 2 else m.key
            if suffix not in wanted:
                continue
            msg = rec.decoded(m, messages.Frame if suffix == keys.FRAME.suffix else messages.DemoControl)
            published = pipeline.feed(suffix, msg)
            out += published
            if isinstance(msg, messages.Frame):
                start_ns = start_ns if frames else msg.stamp_ns
                frames += 1
                if keep is not None and msg.seq in keep:
                    hyps = next(p.msg for p in published if p.key == keys.HYPOTHESES.suffix)
                    obs = next(p.msg for p in published if p.key == keys.OBSERVATION.suffix)
                    seen[msg.seq] = (msg, hyps, obs)
    out += [Published(topic.suffix, produced) for topic, produced in services[-1].finish()]
    pipeline.close()
    if not frames:
        raise RecordingError(f"{path}: no frames on procmem/*/frame")
    executions = [p.msg for p in out if p.key == keys.EXECUTION.suffix]
    return executions, seen, start_ns


def frame_seqs(path: Path) -> list[int]:
    from procmem.recording.reader import open_recording
    from procmem.wire import keys, messages

    with open_recording(path) as rec:
        return [
            rec.decoded(m, messages.Frame).seq
            for m in rec.messages()
            if m.key.endswith("/" + keys.FRAME.suffix)
        ]


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from procmem.cli._paths import output_file
    from procmem.wire import codec

    keep = None
    if args.contact_sheet is not None:
        output_file(args.contact_sheet, "--contact-sheet")
        seqs = frame_seqs(args.recording)
        keep = {seqs[round(i)] for i in np.linspace(0, len(seqs) - 1, min(SHEET_FRAMES, len(seqs)))}
    executions, seen, t0 = run_recording(args.recording, perception_services(args.model, args.skin), keep)
    if args.contact_sheet is not None:
        write_sheet(args.contact_sheet, seen, executions)
    if args.json:
        print(
            json.dumps(
                {"recording": str(args.recording), "executions": [codec.to_dict(e) for e in executions]},
                indent=2,
            )
        )
        return 0
    for e in executions:
        print(
            f"{e.object}:{e.action:<10} frames {e.first_seq}-{e.last_seq}  "
            f"{(e.first_stamp_ns - t0) * 1e-9:.2f}-{(e.last_stamp_ns - t0) * 1e-9:.2f} s  "
            f"({e.frames} frames, vote share {e.vote_share:.2f})"
        )
    print(" ".join(f"{e.object}:{e.action}" for e in executions) or "(no executions)")
    return 0


def write_sheet(path: Path, seen: dict[int, Any], executions: list[Any]) -> None:
    """A grid of the kept frames with their overlays and the execution each was voted into."""
    import cv2
    import numpy as np

    from procmem.adapters.frames import bgr_of, frame_arrays
    from procmem.errors import RecordingError

    cells = []
    for seq in sorted(seen):
        frame, hyps, obs = seen[seq]
        colour, _ = frame_arrays(frame)
        image = np.ascontiguousarray(bgr_of(frame, colour)).copy()
        for k, (h, label) in enumerate(zip(hyps.objects, obs.objects, strict=True)):
            x, y, w, hh = h.box
            thick = 3 if k == obs.target else 1
            cv2.rectangle(image, (x, y), (x + w - 1, y + hh - 1), (0, 230, 255), thick)
            _text(image, label.label, (x + 2, y + 14), 0.5)
        if hyps.hand is not None:
            x, y, w, hh = hyps.hand.box
            cv2.rectangle(image, (x, y), (x + w - 1, y + hh - 1), (255, 0, 255), 2)
            _text(image, obs.action, (x + 2, y + hh + 16), 0.5)
        voted = next((e for e in executions if e.first_seq <= seq <= e.last_seq), None)
        _text(image, f"#{seq}  {f'{voted.object}:{voted.action}' if voted else 'idle'}", (8, 26), 0.8)
        scale = SHEET_WIDTH / image.shape[1]
        cells.append(cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA))
    if not cells:
        raise RecordingError(f"{path}: no frames to draw")
    while len(cells) % SHEET_COLUMNS:
        cells.append(np.zeros_like(cells[0]))
    rows = [np.hstack(cells[i : i + SHEET_COLUMNS]) for i in range(0, len(cells), SHEET_COLUMNS)]
    try:
        ok = cv2.imwrite(str(path), np.vstack(rows))
    except cv2.error:
        ok = False
    if not ok:
        raise RecordingError(f"cannot write {path}")


def _text(image: Any, text: str, at: tuple[int, int], size: float) -> None:
    import cv2

    cv2.putText(image, text, at, cv2.FONT_HERSHEY_SIMPLEX, size, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(image, text, at, cv2.FONT_HERSHEY_SIMPLEX, size, (255, 255, 255), 1, cv2.LINE_AA)
