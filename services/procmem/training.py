"""Training samples from sim recordings: segment every frame, then label what segmentation found.

Object samples are the hypotheses matched to a ground-truth object at IoU >= 0.5 (one-to-one),
labelled with that object's class. Action samples are the frames with a hand hypothesis,
labelled with the truth's action, their features computed exactly as recognition computes them
(same tracker, same target selection, the target's class as the tracker accumulates it from the
trained object classifier's scores).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from procmem import messages
from procmem.core.actions import ActionTracker
from procmem.core.classifiers import Forest, LinearOvR
from procmem.core.matching import match_boxes
from procmem.core.recognizer import OBJECT_DIM, PerceptionModel, frame_features, object_features
from procmem.core.segment import SegmentParams, segment_frame
from procmem.perception_data import labelled_frames

OBJECT_C = 0.1
"""Object SVM regularisation: held-out object accuracy 0.92 (0.91 at C = 1, 0.87 at C = 10)."""
ACTION_TREES = 100
"""Trees of the action forest: held-out action accuracy 0.798 (0.789 with 50 trees, 0.795 with
300 at 3x the size and time); leaves of at least 3 frames (on the raw kinematics alone, 0.82 vs
0.81 at 5 and 0.79 at 10)."""
Segmented = list[tuple[messages.Hypotheses, messages.GroundTruth]]


def segment_recording(path: Path, params: SegmentParams | None = None) -> Segmented:
    """Every frame of a recording through segmentation, with its ground truth."""
    return [(segment_frame(f, params or SegmentParams())[0], t) for f, t in labelled_frames(path)]


def object_samples(streams: Iterable[Segmented]) -> tuple[np.ndarray, np.ndarray]:
    """(object features, labels) of the hypotheses matched to a truth object."""
    descs: list[np.ndarray] = []
    labels: list[str] = []
    for stream in streams:
        for hyps, truth in stream:
            matched = match_boxes([h.box for h in hyps.objects], [o.box for o in truth.objects])
            if not matched:
                continue
            idx = sorted(matched)
            descs.append(object_features([hyps.objects[i] for i in idx], hyps.width))
            labels.extend(truth.objects[matched[i]].label for i in idx)
    if not labels:
        return np.zeros((0, OBJECT_DIM)), np.zeros(0, str)
    return np.vstack(descs), np.asarray(labels)


def action_samples(objects: LinearOvR, streams: Iterable[Segmented]) -> tuple[np.ndarray, np.ndarray]:
    """(action features, truth actions) of every frame with a hand, each stream from its start."""
    feats: list[np.ndarray] = []
    labels: list[str] = []
    for stream in streams:
        tracker = ActionTracker()
        for hyps, truth in stream:
            f = frame_features(objects, tracker, hyps)
            if f.action is not None:
                feats.append(f.action)
                labels.append(truth.action)
    return np.vstack(feats), np.asarray(labels)


@dataclass(frozen=True, slots=True)
class TrainReport:
    recordings: int
    frames: int
    object_samples: dict[str, int]
    action_samples: dict[str, int]


def _counts(y: np.ndarray) -> dict[str, int]:
    values, counts = np.unique(y, return_counts=True)
    return {str(v): int(c) for v, c in zip(values, counts, strict=True)}


def train(
    streams: list[Segmented], *, object_c: float = OBJECT_C, action_trees: int = ACTION_TREES
) -> tuple[PerceptionModel, TrainReport]:
    """Both classifiers from segmented recordings; deterministic (seeded forest, one thread)."""
    X, y = object_samples(streams)
    objects = LinearOvR(C=object_c).fit(X, y)
    A, a = action_samples(objects, streams)
    actions = Forest(n_estimators=action_trees).fit(A, a)
    report = TrainReport(len(streams), sum(len(s) for s in streams), _counts(y), _counts(a))
    return PerceptionModel(objects=objects, actions=actions), report
