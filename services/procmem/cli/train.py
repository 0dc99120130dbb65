"""``procmem train``: train the object and action classifiers from renders or recordings with ground truth.

Examples::

    procmem train --config services/procmem/models/perception-train.json --out services/procmem/models/perception.npz
    procmem train --config my-set.json --out model.npz --jobs 2 --json
    procmem train --recordings '/tmp/sim/random-*.mcap' --out model.npz

``--config`` renders the training set itself, deterministically from the seeds and ranges in a
small JSON file (``procmem.workflows.training_set``): the bundled model is rebuilt byte for byte
by the first example. ``--recordings`` trains on recordings with ground truth instead. Every
frame is segmented as the segmentation service does it; hypotheses matched to a truth object
(IoU >= 0.5) train the object SVMs, and frames with a hand train the action random forest (the
actions and idle), at most ``sample_hz`` frames per second of each render. Training is
deterministic (seeded, one thread; ``--jobs`` only renders in parallel). The model file is plain
arrays (npz): SVM weights and biases, the forest's nodes, class names, the feature version and
the training config it came from; ``procmem run recognition --model FILE`` uses it.
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "train",
        help="train the perception classifiers from renders or recordings with ground truth",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--config", metavar="JSON", help="render the training set from this config")
    source.add_argument("--recordings", metavar="GLOB", help="sim recordings (quote the glob)")
    p.add_argument("--out", required=True, metavar="NPZ", help="model file to write")
    p.add_argument("--jobs", type=int, default=1, help="processes rendering in parallel (default 1)")
    p.add_argument(
        "--object-c", type=float, help="SVM C of the object classifier (default: the config's, 0.1)"
    )
    p.add_argument("--action-trees", type=int, help="trees of the action forest (default: the config's, 100)")
    p.add_argument("--action-leaves", type=int, help="leaves per tree at most (default: the config's)")
    p.add_argument("--json", action="store_true", help="print the sample counts as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses
    from pathlib import Path

    from procmem.errors import ConfigError, InputError
    from procmem.persistence.models import save_model
    from procmem.recording.labelled import recording_paths
    from procmem.workflows.training import render_training_set, segment_recording, train
    from procmem.workflows.training_set import TrainingConfig

    if args.jobs < 1:
        raise ConfigError("--jobs", args.jobs, "must be >= 1")
    if args.config is not None:
        try:
            text = Path(args.config).read_text()
        except OSError as exc:
            raise ConfigError("--config", args.config, exc.strerror or "unreadable") from None
        config = TrainingConfig.from_json(text, args.config)
        streams, source = render_training_set(config, args.jobs), args.config
    else:
        config, text = TrainingConfig(()), ""
        streams = [segment_recording(p) for p in recording_paths(args.recordings)]
        source = args.recordings
    params = config.train_params()
    for key in ("object_c", "action_trees", "action_leaves"):
        if getattr(args, key) is not None:
            params[key] = getattr(args, key)
    try:
        model, report = train(streams, **params)
    except ValueError as exc:
        raise InputError(f"cannot train from {source}: {exc}") from None
    save_model(dataclasses.replace(model, training_config=text), args.out)
    if args.json:
        print(json.dumps({**dataclasses.asdict(report), "out": args.out}, indent=2))
    else:
        print(f"trained on {report.frames} frames of {report.recordings} recordings -> {args.out}")
        print("  objects: " + ", ".join(f"{k} {v}" for k, v in report.object_samples.items()))
        print("  actions: " + ", ".join(f"{k} {v}" for k, v in report.action_samples.items()))
    return 0
