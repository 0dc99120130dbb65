"""``procmem eval executions``: score the voted executions of recordings against their ground truth.

Examples::

    procmem eval executions --recordings 'recordings/train/*.mcap'
    procmem eval executions --recordings 'recordings/train/*.mcap' --flip 0.1 --json
    procmem eval executions --recordings '/tmp/heldout/*.mcap' --source perception
    procmem eval executions --recordings 'recordings/cue/*.mcap' --window-s 0.7 --min-duration-s 0.3

Each recording is run through a fresh voting service in-process (``--source truth``: observations
built from its GroundTruth, ``--flip P`` giving a fraction P of frames a random wrong label, seeded;
``--source perception``: its frames through the segmentation and recognition services). Reported:
the segmental edit score (mean per recording), F1@{10,25,50} (counts summed over recordings; idle
is not a segment) and the fraction of recordings whose execution sequence is exactly the truth's.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from procmem.services.voting_args import add_voting_args, voting_params

OVERLAPS = (0.10, 0.25, 0.50)


def register(sub: Any) -> None:
    p = sub.add_parser(
        "executions",
        help="voted executions vs ground truth: edit score, F1@k, exact sequences",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--recordings", required=True, metavar="GLOB", help="MCAP recordings with ground truth")
    p.add_argument(
        "--source", choices=("truth", "perception"), default="truth", help="where observations come from"
    )
    p.add_argument(
        "--flip", type=float, default=0.0, metavar="P", help="fraction of truth frames mislabelled"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the label flips")
    add_voting_args(p)
    p.add_argument("--model", metavar="NPZ", help="perception model for --source perception")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import glob
    import json

    from procmem.core import voting as core
    from procmem.errors import ConfigError, RecordingError

    if not 0.0 <= args.flip <= 1.0:
        raise ConfigError("--flip", args.flip, "must be in [0, 1]")
    if args.flip and args.source != "truth":
        raise ConfigError("--flip", args.flip, "only applies to --source truth")
    paths = sorted(Path(p) for p in glob.glob(args.recordings, recursive=True))
    if not paths:
        raise RecordingError(f"no recordings match {args.recordings!r}")
    params = voting_params(args)
    build = perception_services(args.model) if args.source == "perception" else None
    rows = [_evaluate(path, args, params, build) for path in paths]
    counts = {k: [sum(r["f1_counts"][str(k)][i] for r in rows) for i in range(3)] for k in OVERLAPS}
    summary = {
        "recordings": len(rows),
        "exact": sum(r["exact"] for r in rows),
        "exact_fraction": sum(r["exact"] for r in rows) / len(rows),
        "edit": sum(r["edit"] for r in rows) / len(rows),
        "frame_accuracy": sum(r["frame_accuracy"] for r in rows) / len(rows),
        **{f"f1@{round(k * 100)}": core.f1_score(*counts[k]) for k in OVERLAPS},
        "marks_in_order": all(r["marks_in_order"] for r in rows),
    }
    from procmem.services.voting import VotingService

    service = VotingService(**params)
    setup = {
        "source": args.source,
        "flip": args.flip,
        "seed": args.seed,
        "window_s": service.voter.window_s,
        "min_duration_s": service.voter.min_duration_s,
    }
    if args.json:
        print(json.dumps({**setup, "summary": summary, "recordings": rows}, indent=2))
        return 0
    print(" ".join(f"{k}={v}" for k, v in setup.items()))
    for r in rows:
        mark = "ok " if r["exact"] else "BAD"
        print(
            f"{mark} {r['path']}: edit {r['edit']:.3f}, {len(r['executions'])}/{len(r['truth'])} executions"
        )
        if not r["exact"]:
            print(f"    truth:     {pairs(r['truth'])}\n    predicted: {pairs(r['executions'])}")
    print(
        f"exact {summary['exact']}/{summary['recordings']} ({summary['exact_fraction']:.1%}), "
        f"edit {summary['edit']:.4f}, frames right before voting {summary['frame_accuracy']:.1%}, "
        + ", ".join(f"F1@{round(k * 100)} {summary[f'f1@{round(k * 100)}']:.4f}" for k in OVERLAPS)
        + ("" if summary["marks_in_order"] else ", MARKS OUT OF ORDER")
    )
    return 0


def pairs(segments: list[list[Any]]) -> str:
    return " ".join(f"{o}:{a}" for (o, a), _, _ in segments) or "-"


def perception_services(model_path: str | None) -> Any:
    """A factory of fresh (segmentation, recognition) services, the model loaded once."""
    from procmem.errors import InputError

    try:
        from procmem.persistence.models import DEFAULT_MODEL, load_model
        from procmem.services.recognition import RecognitionService
        from procmem.services.segmentation import SegmentationService
    except ImportError as exc:
        raise InputError(f"--source perception needs the perception services: {exc}") from None
    model = load_model(model_path or DEFAULT_MODEL)
    return lambda: [SegmentationService(), RecognitionService(model)]


def _evaluate(path: Path, args: argparse.Namespace, params: dict[str, float], build: Any) -> dict[str, Any]:
    """Run one recording through voting; its truth and predicted segments and their scores."""
    import zlib

    import numpy as np

    from procmem.recording.reader import open_recording
    from procmem.wire import codec, keys

    rng = np.random.default_rng([args.seed, zlib.crc32(path.name.encode())])
    wanted = {keys.TRUTH.suffix, keys.DEMO_CONTROL.suffix} | ({keys.FRAME.suffix} if build else set())

    def stream() -> Any:
        with open_recording(path) as rec:
            for m in rec.messages():
                suffix = m.key.split("/", 2)[2] if m.key.count("/") >= 2 else m.key
                if suffix in wanted:
                    yield suffix, codec.decode(m.payload, m.encoding)

    return evaluate_stream(str(path), stream(), params, build, args.flip, rng)


def evaluate_stream(
    name: str, stream: Any, params: dict[str, float], build: Any, flip: float = 0.0, rng: Any = None
) -> dict[str, Any]:
    """Score the voted executions of a stream of (key suffix, message): frames (through fresh
    perception services from ``build``, if given), their ground truth (observations from it
    otherwise, a share ``flip`` mislabelled with ``rng``) and demonstration marks."""
    from procmem.core import voting as core
    from procmem.errors import RecordingError
    from procmem.services.pipeline import InProcessPipeline
    from procmem.services.voting import VotingService
    from procmem.wire import keys, messages

    services = [*(build() if build else []), VotingService(**params)]
    pipeline = InProcessPipeline(services)
    truth: list[messages.GroundTruth] = []
    marks: list[messages.DemoControl] = []
    observed: list[messages.Observation] = []
    out: list[Any] = []
    for suffix, msg in stream:
        if isinstance(msg, messages.GroundTruth):
            truth.append(msg)
            if build is None:
                obs = _observation(msg, flip, rng)
                observed.append(obs)
                out += pipeline.feed(keys.OBSERVATION.suffix, obs)
        elif isinstance(msg, messages.DemoControl):
            marks.append(msg)
            out += pipeline.feed(suffix, msg)
        elif build is not None:
            out += pipeline.feed(suffix, msg)
    pipeline.close()
    if not truth:
        raise RecordingError(f"{name}: no ground truth on procmem/*/truth")
    observed += [p.msg for p in out if p.key == keys.OBSERVATION.suffix]
    executions = [p.msg for p in out if p.key == keys.EXECUTION.suffix]
    forwarded = [p.msg for p in out if p.key == keys.EXECUTION_DEMO.suffix]
    predicted = [((e.object, e.action), e.first_seq, e.last_seq) for e in executions]
    expected = truth_segments(truth)
    labels = [s[0] for s in predicted]
    truth_labels = [s[0] for s in expected]
    return {
        "path": name,
        "truth": [[list(lab), a, b] for lab, a, b in expected],
        "executions": [[list(lab), a, b] for lab, a, b in predicted],
        "vote_share": [e.vote_share for e in executions],
        "exact": labels == truth_labels,
        "frame_accuracy": frame_accuracy(truth, observed),
        "edit": core.edit_score(labels, truth_labels),
        "f1_counts": {str(k): list(core.f1_counts(predicted, expected, k)) for k in OVERLAPS},
        "marks_in_order": forwarded == marks,
    }


def frame_accuracy(truth: list[Any], observed: list[Any]) -> float:
    """Share of frames whose observed (object, action) or idle is the truth's (before voting)."""
    from procmem.adapters.observations import observed_label
    from procmem.errors import ProcmemError

    def label(obs: Any) -> Any:
        try:
            return observed_label(obs)
        except ProcmemError:
            return "invalid"

    seen = {o.seq: label(o) for o in observed}
    right = sum(seen.get(t.seq, "missing") == _truth_label(t) for t in truth)
    return right / len(truth)


def _truth_label(t: Any) -> Any:
    return None if t.action == "idle" or t.object is None else (t.object, t.action)


def truth_segments(truth: list[Any]) -> list[Any]:
    """The true executions: runs of frames with the same (object, action, execution index), not idle."""
    segments: list[list[Any]] = []
    last_key = None
    for t in truth:
        label = _truth_label(t)
        key = None if label is None else (*label, t.execution)
        if key is not None and key == last_key:
            segments[-1][2] = t.seq
        elif key is not None:
            segments.append([(t.object, t.action), t.seq, t.seq])
        last_key = key
    return [tuple(s) for s in segments]


def _observation(t: Any, flip: float, rng: Any) -> Any:
    """The Observation a perfect recogniser would give for a frame, or a flipped one."""
    from procmem.core.tasks import OBJECTS
    from procmem.wire import messages

    objects = [messages.ObjectLabel(label=o.label, score=1.0, box=list(o.box)) for o in t.objects]
    label = _truth_label(t)
    draw, pick = rng.random(), int(rng.integers(len(OBJECTS) * len(messages.ACTIONS)))
    if draw < flip:
        vocabulary = [None, *((o, a) for o in OBJECTS for a in messages.ACTIONS)]
        label = [x for x in vocabulary if x != label][pick]
    target = None
    if label is not None:
        names = [o.label for o in objects]
        if label[0] not in names:
            objects.append(messages.ObjectLabel(label=label[0], score=0.0, box=[0, 0, 1, 1]))
            names.append(label[0])
        target = names.index(label[0])
    return messages.Observation(
        seq=t.seq,
        stamp_ns=t.stamp_ns,
        frame_id="sim",
        objects=objects,
        action=label[1] if label else messages.IDLE,
        action_score=1.0,
        target=target,
    )
