"""Training samples from sim recordings: segment every frame, then label what segmentation found.

Object samples are the hypotheses matched to a ground-truth object at IoU >= 0.5 (one-to-one),
labelled with that object's class. Action samples are the frames with a hand hypothesis,
labelled with the truth's action, their features computed exactly as recognition computes them
(same tracker, same target selection, the target's class as the tracker accumulates it from the
trained object classifier's scores).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from procmem.adapters.hypotheses import core_hypotheses, segment_frame
from procmem.adapters.sim import sim_frames
from procmem.core.actions import ActionTracker
from procmem.core.classifiers import Forest, LinearOvR
from procmem.core.hypotheses import Hypotheses
from procmem.core.matching import match_boxes
from procmem.core.recognizer import OBJECT_DIM, PerceptionModel, frame_features, object_features
from procmem.core.segment import SegmentParams
from procmem.core.sim import SimConfig, Simulation
from procmem.recording.labelled import labelled_frames
from procmem.wire import messages
from procmem.workflows.training_set import TrainingConfig

OBJECT_C = 0.1
"""Object SVM regularisation, chosen on held-out recordings (docs/perception.md, "Settings chosen by measurement")."""
ACTION_TREES = 100
"""Trees of the action forest (its leaves hold at least 3 frames); chosen on held-out recordings
(docs/perception.md, "Settings chosen by measurement")."""
Segmented = list[tuple[Hypotheses, messages.GroundTruth]]


def segment_recording(path: Path, params: SegmentParams | None = None) -> Segmented:
    """Every frame of a recording through segmentation, with its ground truth."""
    params = params or SegmentParams()
    return [(core_hypotheses(segment_frame(f, params)[0]), t) for f, t in labelled_frames(path)]


def sampled(stream: Segmented, hz: float | None) -> list[bool]:
    """Which frames of a stream become samples: at most ``hz`` per second of capture time (all
    when None), so a render's weight in the set is its length, not its frame rate."""
    if hz is None:
        return [True] * len(stream)
    keep, last = [], None
    for hyps, _ in stream:
        take = last is None or hyps.stamp_ns - last >= round(1e9 / hz) - SAMPLE_SLACK_NS
        keep.append(take)
        last = hyps.stamp_ns if take else last
    return keep


SAMPLE_SLACK_NS = 2_000_000
"""Stamps within 2 ms of the sampling interval count as on it (jittered stamps)."""


def object_samples(streams: Iterable[Segmented], hz: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(object features, labels) of the hypotheses matched to a truth object, in the sampled
    frames."""
    descs: list[np.ndarray] = []
    labels: list[str] = []
    for stream in streams:
        for (hyps, truth), take in zip(stream, sampled(stream, hz), strict=True):
            if not take:
                continue
            matched = match_boxes([h.box for h in hyps.objects], [o.box for o in truth.objects])
            if not matched:
                continue
            idx = sorted(matched)
            descs.append(object_features([hyps.objects[i] for i in idx], hyps.width))
            labels.extend(truth.objects[matched[i]].label for i in idx)
    if not labels:
        return np.zeros((0, OBJECT_DIM)), np.zeros(0, str)
    return np.vstack(descs), np.asarray(labels)


def action_samples(
    objects: LinearOvR, streams: Iterable[Segmented], hz: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(action features, truth actions, truth objects acted on ('' when idle)) of the sampled
    frames with a hand, each stream tracked from its start through every frame."""
    feats: list[np.ndarray] = []
    labels: list[str] = []
    acted_on: list[str] = []
    for stream in streams:
        tracker = ActionTracker()
        for (hyps, truth), take in zip(stream, sampled(stream, hz), strict=True):
            f = frame_features(objects, tracker, hyps)
            tracker.note_action(truth.action, hyps.stamp_ns)  # what recognition strives to say
            if f.action is not None and take:
                feats.append(f.action)
                labels.append(truth.action)
                acted_on.append(truth.object or "")
    return np.vstack(feats), np.asarray(labels), np.asarray(acted_on)


PRIOR_SMOOTHING = 30.0
"""Frames added to every (object, action) count of ``action_prior``, so an object seen with one
action in training still allows the others; chosen by measurement (docs/perception.md, "Action
prior")."""


def action_prior(
    object_classes: np.ndarray, action_classes: np.ndarray, actions: np.ndarray, acted_on: np.ndarray
) -> np.ndarray:
    """(object classes, action classes): how often each action was done on each object in the
    training frames (truth), smoothed, as p(action | object) over the non-idle actions divided
    by its largest value; idle weighs 1, and an object never acted on weighs every action 1.

    The forest sees the target's class as one of 34 features and calls the hand pressing the
    toaster's lever put_down (0.45 against 0.3 for push_down); the data says the toaster is
    only ever pushed down. Recognition multiplies the forest's shares by the target class's row."""
    prior = np.ones((len(object_classes), len(action_classes)))
    acts = [k for k, a in enumerate(action_classes) if a != messages.IDLE]
    for i, c in enumerate(object_classes):
        counts = np.array([np.sum((acted_on == c) & (actions == action_classes[k])) for k in acts], float)
        p = counts + PRIOR_SMOOTHING
        prior[i, acts] = p / p.max()
    return prior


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
    streams: list[Segmented],
    *,
    object_c: float = OBJECT_C,
    action_trees: int = ACTION_TREES,
    action_leaves: int | None = None,
    sample_hz: float | None = None,
) -> tuple[PerceptionModel, TrainReport]:
    """Both classifiers from segmented recordings; deterministic (seeded forest, one thread)."""
    X, y = object_samples(streams, sample_hz)
    objects = LinearOvR(C=object_c).fit(X, y)
    A, a, on = action_samples(objects, streams, sample_hz)
    actions = Forest(n_estimators=action_trees, max_leaf_nodes=action_leaves).fit(A, a)
    prior = action_prior(objects.classes_, actions.classes_, a, on)
    report = TrainReport(len(streams), sum(len(s) for s in streams), _counts(y), _counts(a))
    return PerceptionModel(objects=objects, actions=actions, action_prior=prior), report


def render_segmented(cfg: SimConfig) -> Segmented:
    """One render's published frames through segmentation, with their ground truth (its masks
    dropped: training needs the boxes only)."""
    sim, params = Simulation(cfg), SegmentParams()
    out = []
    for frame, truth in sim_frames(sim):
        objects = [dataclasses.replace(o, mask=b"") for o in truth.objects]
        hyps = core_hypotheses(segment_frame(frame, params)[0])
        out.append((hyps, dataclasses.replace(truth, objects=objects)))
    return out


def render_training_set(config: TrainingConfig, jobs: int = 1) -> list[Segmented]:
    """Every render of ``config``, segmented, in the config's order (``jobs`` worker processes
    render in parallel; the result does not depend on how many)."""
    configs = list(config.sim_configs())
    if jobs <= 1:
        return [render_segmented(c) for c in configs]
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(jobs) as pool:
        return pool.map(render_segmented, configs, chunksize=1)
