"""``procmem teach``: teach the perception model a real object from a recording, and name it.

Examples::

    procmem teach task1.mcap --acted-on toy -o toy.npz
    procmem teach task1.mcap --acted-on toy --model toy.npz -o toy2.npz
    procmem teach shelf.mcap --acted-on cup --box 12:210,80,60,70=bin -o cup-bin.npz

``--acted-on NAME``: the object the hand holds or touches in the recording (the recognizer's
acted-on object, in the frames where it is within holding reach of the hand) is class NAME.
``--box SEQ:x,y,w,h=NAME`` (repeatable): the hypothesis matching that box in frame SEQ, followed
through the frames while it stays put, is class NAME (an object the hand does not touch). Each
name gets one more detector, trained on its hypotheses against the other hypotheses of the same
frames and the objects of a few renders (what the model already knows); every class of ``--model`` (default: the bundled model) is kept, a name it has is
extended. The frames are segmented as ``procmem run segmentation --skin`` does. The output is a model file for ``procmem run recognition --model``, ``procmem executions
--model`` and every ``procmem eval`` command that takes ``--model``.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

BOX = re.compile(r"^(?P<seq>\d+):(?P<box>\d+,\d+,\d+,\d+)=(?P<name>\S+)$")


def _box(text: str) -> tuple[int, list[int], str]:
    m = BOX.match(text)
    if m is None:
        raise argparse.ArgumentTypeError(f"{text!r} is not SEQ:x,y,w,h=NAME")
    box = [int(v) for v in m["box"].split(",")]
    if box[2] <= 0 or box[3] <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: the box needs a positive width and height")
    return int(m["seq"]), box, m["name"]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "teach",
        help="teach the perception model a real object (the one the hand acts on, or a box)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("recording", type=Path, metavar="RECORDING", help="an MCAP recording with frames")
    p.add_argument("--acted-on", metavar="NAME", help="the class of the object the hand acts on")
    p.add_argument(
        "--box", type=_box, action="append", default=[], metavar="SEQ:x,y,w,h=NAME", help="a boxed object"
    )
    p.add_argument("--model", metavar="NPZ", help="the model to extend (default: the bundled one)")
    p.add_argument(
        "--skin",
        default="rule",
        metavar="rule|histogram|NPZ",
        help="skin detector: rule (default), histogram (the bundled skin model: real cameras) or a model file",
    )
    p.add_argument("-o", "--out", type=Path, required=True, metavar="NPZ", help="the taught model")
    p.set_defaults(func=run)


def segmented(path: Path, skin: str) -> list[Any]:
    """The core Hypotheses of every frame of ``path``, as the segmentation service finds them."""
    from procmem.adapters.hypotheses import core_hypotheses
    from procmem.errors import RecordingError
    from procmem.recording.reader import open_recording
    from procmem.services.segmentation import SegmentationService, skin_detector
    from procmem.wire import keys, messages

    service = SegmentationService(skin=skin_detector(skin))
    frames = []
    with open_recording(path) as rec:
        for m in rec.messages():
            if m.key.endswith("/" + keys.FRAME.suffix):
                ((_, hyps),) = service.handle(keys.FRAME.suffix, rec.decoded(m, messages.Frame))
                frames.append(core_hypotheses(hyps))
    if not frames:
        raise RecordingError(f"{path}: no frames on procmem/*/frame")
    return frames


def run(args: argparse.Namespace) -> int:
    from procmem.cli._paths import output_file
    from procmem.errors import ConfigError
    from procmem.persistence.models import DEFAULT_MODEL, load_model, save_model
    from procmem.workflows.teaching import acted_on, boxed, rendered_objects, teach

    if not args.acted_on and not args.box:
        raise ConfigError("teach", None, "give --acted-on NAME and/or --box SEQ:x,y,w,h=NAME")
    output_file(args.out, "-o")
    model = load_model(args.model or DEFAULT_MODEL)
    frames = segmented(args.recording, args.skin)
    named: dict[str, list[tuple[int, int]]] = {}
    if args.acted_on:
        named[args.acted_on] = acted_on(frames)
    for seq, box, name in args.box:
        named.setdefault(name, []).extend(boxed(frames, seq, box))
    try:
        taught, report = teach(model, frames, named, rendered_objects())
    except ValueError as exc:
        raise ConfigError("teach", str(args.recording), str(exc)) from None
    save_model(taught, args.out)
    for name, samples in report.samples.items():
        seqs = sorted({frames[i].seq for i, _ in samples})
        print(
            f"{name}: {len(samples)} hypotheses in frames {seqs[0]}-{seqs[-1]} against {report.counter[name]} others"
        )
    print(f"{args.out}: classes {', '.join(str(c) for c in taught.objects.classes_)}")
    return 0
