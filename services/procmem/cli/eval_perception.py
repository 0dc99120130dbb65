"""``procmem eval perception``: segmentation and recognition against the sim's ground truth.

Examples::

    procmem eval perception --recordings 'recordings/random/*.mcap'
    procmem eval perception --recordings '/tmp/test/random-9*.mcap' --model model.npz --json

Each recording's frames go through segmentation and a fresh recognition (the bundled model
unless ``--model``). Reported, pooled over all frames: hypothesis recall and precision at
IoU >= 0.5 (one-to-one matching), recall of the objects the arm does not occlude (visible
fraction >= 0.9, not held), object accuracy (matched hypotheses labelled with their truth
class), action accuracy (every frame; no hand means idle), the acted-on object's accuracy
(frames where both truth and prediction name an action other than idle), and the action and
object confusion matrices (rows truth, columns predicted).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

UNOCCLUDED = 0.9
"""Visible fraction from which an object counts as not occluded by the arm."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "perception",
        help="hypothesis recall/precision, object and action accuracy against ground truth",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--recordings", required=True, metavar="GLOB", help="sim recordings (quote the glob)")
    p.add_argument("--model", metavar="NPZ", help="perception model (default: the bundled one)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


class Tally:
    """Counts behind every figure of the report."""

    def __init__(self, actions: list[str], objects: list[str]) -> None:
        import numpy as np

        self.actions, self.objects = actions, objects
        self.action_confusion = np.zeros((len(actions), len(actions)), int)
        self.object_confusion = np.zeros((len(objects), len(objects)), int)
        self.tp = self.fp = self.fn = self.unoccluded = self.unoccluded_found = 0
        self.frames = self.target_frames = self.target_correct = 0

    def add(self, hyps: Any, obs: Any, truth: Any) -> None:
        from procmem.core.matching import match_boxes

        self.frames += 1
        matched = match_boxes([h.box for h in hyps.objects], [o.box for o in truth.objects])
        self.tp += len(matched)
        self.fp += len(hyps.objects) - len(matched)
        self.fn += len(truth.objects) - len(matched)
        found = set(matched.values())
        for j, o in enumerate(truth.objects):
            if o.visible_fraction >= UNOCCLUDED and not o.held:
                self.unoccluded += 1
                self.unoccluded_found += j in found
        for i, j in matched.items():
            self.object_confusion[
                self._index(self.objects, truth.objects[j].label),
                self._index(self.objects, obs.labels[i]),
            ] += 1
        self.action_confusion[
            self._index(self.actions, truth.action), self._index(self.actions, obs.action)
        ] += 1
        if truth.object is not None and truth.action != "idle" and obs.action != "idle":
            self.target_frames += 1
            self.target_correct += obs.target is not None and obs.labels[obs.target] == truth.object

    @staticmethod
    def _index(names: list[str], name: str) -> int:
        from procmem.errors import InputError

        if name not in names:
            raise InputError(f"unknown class {name!r} (known: {', '.join(names)})")
        return names.index(name)

    def report(self) -> dict[str, Any]:
        def ratio(a: int, b: int) -> float:
            return a / b if b else 0.0

        oc, ac = self.object_confusion, self.action_confusion
        return {
            "frames": self.frames,
            "hypothesis_recall": ratio(self.tp, self.tp + self.fn),
            "hypothesis_precision": ratio(self.tp, self.tp + self.fp),
            "unoccluded_recall": ratio(self.unoccluded_found, self.unoccluded),
            "object_accuracy": ratio(int(oc.trace()), int(oc.sum())),
            "action_accuracy": ratio(int(ac.trace()), int(ac.sum())),
            "target_accuracy": ratio(self.target_correct, self.target_frames),
            "counts": {
                "matched": self.tp,
                "false_positives": self.fp,
                "missed": self.fn,
                "unoccluded": self.unoccluded,
            },
            "actions": self.actions,
            "action_confusion": ac.tolist(),
            "objects": self.objects,
            "object_confusion": oc.tolist(),
        }


def _matrix(names: list[str], m: list[list[int]]) -> str:
    width = max(8, *(len(n) for n in names)) + 1
    head = " " * width + "".join(f"{n[:8]:>9}" for n in names)
    return "\n".join(
        [head, *(f"{n:<{width}}" + "".join(f"{v:>9}" for v in row) for n, row in zip(names, m, strict=True))]
    )


def run(args: argparse.Namespace) -> int:
    from procmem.core.recognizer import Recognizer
    from procmem.core.tasks import ACTIONS, IDLE, OBJECTS
    from procmem.persistence.models import DEFAULT_MODEL, load_model
    from procmem.recording.labelled import recording_paths
    from procmem.workflows.training import segment_recording

    model = load_model(args.model or DEFAULT_MODEL)
    tally = Tally([*ACTIONS, IDLE], list(OBJECTS))
    for path in recording_paths(args.recordings):
        recognizer = Recognizer(model)
        for hyps, truth in segment_recording(path):
            tally.add(hyps, recognizer.observe(hyps), truth)
    r = tally.report()
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"frames {r['frames']}")
    for k in (
        "hypothesis_recall",
        "hypothesis_precision",
        "unoccluded_recall",
        "object_accuracy",
        "action_accuracy",
        "target_accuracy",
    ):
        print(f"{k:<22} {r[k]:.4f}")
    print(
        "\naction confusion (rows truth, columns predicted)\n" + _matrix(r["actions"], r["action_confusion"])
    )
    print(
        "\nobject confusion (rows truth, columns predicted)\n" + _matrix(r["objects"], r["object_confusion"])
    )
    return 0
