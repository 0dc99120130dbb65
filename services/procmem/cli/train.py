"""``procmem train``: train the object and action classifiers from sim recordings with ground truth.

Examples::

    procmem train --recordings 'recordings/random/*.mcap' --out services/procmem/models/perception.npz
    procmem train --recordings '/tmp/sim/random-*.mcap' --out model.npz --json

Every frame is segmented as the segmentation service does it; hypotheses matched to a truth
object (IoU >= 0.5) train the object SVMs, and every frame with a hand trains the action random
forest (the actions and idle). Training is deterministic (seeded, one thread): the same
recordings give the same file. The model file is plain arrays (npz): SVM weights and biases,
the forest's nodes, class names and the feature version; ``procmem run recognition --model
FILE`` uses it.
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "train",
        help="train the perception classifiers from recordings with ground truth",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--recordings", required=True, metavar="GLOB", help="sim recordings (quote the glob)")
    p.add_argument("--out", required=True, metavar="NPZ", help="model file to write")
    p.add_argument("--object-c", type=float, default=0.1, help="SVM C of the object classifier (default 0.1)")
    p.add_argument(
        "--action-trees", type=int, default=100, help="trees of the action random forest (default 100)"
    )
    p.add_argument("--json", action="store_true", help="print the sample counts as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from procmem.errors import InputError
    from procmem.persistence.models import save_model
    from procmem.recording.labelled import recording_paths
    from procmem.workflows.training import segment_recording, train

    streams = [segment_recording(p) for p in recording_paths(args.recordings)]
    try:
        model, report = train(streams, object_c=args.object_c, action_trees=args.action_trees)
    except ValueError as exc:
        raise InputError(f"cannot train from {args.recordings}: {exc}") from None
    save_model(model, args.out)
    if args.json:
        print(json.dumps({**dataclasses.asdict(report), "out": args.out}, indent=2))
    else:
        print(f"trained on {report.frames} frames of {report.recordings} recordings -> {args.out}")
        print("  objects: " + ", ".join(f"{k} {v}" for k, v in report.object_samples.items()))
        print("  actions: " + ", ".join(f"{k} {v}" for k, v in report.action_samples.items()))
    return 0
