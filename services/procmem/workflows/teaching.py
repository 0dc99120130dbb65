"""Teach a perception model an object from a recording: the object the hand acts on, or a boxed one.

The renders' classifiers never saw a real object. Teaching adds, for each name, one more linear
detector (``LinearOvR.extend``): trained on that object's hypotheses in the recording against
every other hypothesis of the same frames and the rendered objects the model knows, so it
answers for the new appearance and not for theirs, and every class the model knew keeps its
weights. A name the model has is extended (the class now answers for
its rendered and its real look, whichever scores higher); a new name becomes a new class, which
the action classifier never saw acted on (its one-hot stays zero, its action prior is 1).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from procmem.core.actions import ActionTracker, holds
from procmem.core.classifiers import LinearOvR
from procmem.core.hypotheses import Hypotheses
from procmem.core.matching import iou
from procmem.core.recognizer import PerceptionModel, object_features
from procmem.workflows.training import OBJECT_C

MIN_SAMPLES = 3
"""Frames an object must be seen in to be taught."""
SAME = 0.5
"""IoU of two hypotheses' boxes in consecutive frames that makes them the same still object."""
APART = 0.3
KNOWN_SEEDS = range(1, 3)
"""Renders whose objects are counter-examples for every taught detector (the bundled random
recordings' first two seeds)."""
KNOWN_STRIDE = 3
KNOWN_EXECUTIONS = 7
"""A hypothesis overlapping a taught one by less than this IoU is a counter-example."""

Sample = tuple[int, int]
"""(frame index, hypothesis index)."""


@dataclass(frozen=True, slots=True)
class Taught:
    """What teaching used: for each name, its hypotheses and the counter-examples."""

    samples: dict[str, list[Sample]]
    counter: dict[str, int]


def acted_on(frames: list[Hypotheses]) -> list[Sample]:
    """The hypotheses the hand holds or touches, frame by frame: the recognizer's acted-on object
    (``ActionTracker``) where it lies within holding reach of the hand."""
    tracker = ActionTracker()
    found = []
    for i, hyps in enumerate(frames):
        target = tracker.choose_target(hyps)
        tracker.features(hyps, target)
        hand = hyps.hand
        if (
            target is not None
            and hand is not None
            and holds(hand, hyps.objects[target], hyps.width, True, 0.0)
        ):
            found.append((i, target))
    return found


def boxed(frames: list[Hypotheses], seq: int, box: list[int]) -> list[Sample]:
    """The hypothesis best matching ``box`` in the frame of ``seq`` (IoU >= ``SAME``), followed
    back and forth through the frames while it stays put (the same box, IoU >= ``SAME``)."""
    start = next((i for i, h in enumerate(frames) if h.seq == seq), None)
    if start is None:
        return []
    found: list[Sample] = []
    for step in (-1, 1):
        ref, i = box, start if step == 1 else start - 1
        while 0 <= i < len(frames):
            scores = [iou(o.box, ref) for o in frames[i].objects]
            if not scores or max(scores) < SAME:
                break
            k = int(np.argmax(scores))
            found.append((i, k))
            ref, i = frames[i].objects[k].box, i + step
    return sorted(found)


def counter_examples(frames: list[Hypotheses], samples: list[Sample]) -> list[Sample]:
    """Every other hypothesis of the frames the samples come from, apart from them."""
    taken: dict[int, list[list[int]]] = {}
    for i, k in samples:
        taken.setdefault(i, []).append(frames[i].objects[k].box)
    return [
        (i, k)
        for i, boxes in taken.items()
        for k, o in enumerate(frames[i].objects)
        if all(iou(o.box, b) < APART for b in boxes)
    ]


def features(frames: list[Hypotheses], samples: list[Sample]) -> np.ndarray:
    return np.vstack([object_features([frames[i].objects[k]], frames[i].width) for i, k in samples])


def rendered_objects(seeds: range = KNOWN_SEEDS) -> np.ndarray:
    """Object features of the hypotheses segmented in renders of random-scenario ``seeds`` (every
    ``KNOWN_STRIDE``-th frame): the rendered objects every existing class was trained on, which a
    new detector must not answer for."""
    from procmem.adapters.hypotheses import core_hypotheses, segment_frame
    from procmem.adapters.sim import sim_frame
    from procmem.core.sim import SimConfig, Simulation

    feats = []
    for seed in seeds:
        sim = Simulation(SimConfig("random", seed, fps=10.0, distractors=2, executions=KNOWN_EXECUTIONS))
        for seq in range(0, len(sim), KNOWN_STRIDE):
            hyps = core_hypotheses(segment_frame(sim_frame(sim, seq)[0])[0])
            if hyps.objects:
                feats.append(object_features(hyps.objects, hyps.width))
    return np.vstack(feats)


def teach(
    model: PerceptionModel,
    frames: list[Hypotheses],
    named: dict[str, list[Sample]],
    known: np.ndarray | None = None,
) -> tuple[PerceptionModel, Taught]:
    """``model`` with one more detector per name (ValueError when a name has too few samples);
    ``known``: object features of what the model already knows (``rendered_objects``), more
    counter-examples."""
    objects = LinearOvR.from_arrays(model.objects.to_arrays("o"), "o")  # a copy to extend
    counter: dict[str, int] = {}
    for name, samples in named.items():
        if len(samples) < MIN_SAMPLES:
            raise ValueError(f"{name} is seen in {len(samples)} frames, at least {MIN_SAMPLES} are needed")
        others = counter_examples(frames, [s for group in named.values() for s in group])
        positive = features(frames, samples)
        negative = features(frames, others) if others else np.zeros((0, positive.shape[1]))
        if known is not None:
            negative = np.vstack([negative, known])
        if not len(negative):
            raise ValueError(f"{name}: the frames it is seen in hold nothing else to tell it from")
        labels = np.array([name] * len(positive) + ["~" + name] * len(negative))
        # the few sightings weigh as much as the many counter-examples
        detector = LinearOvR(C=OBJECT_C, class_weight="balanced").fit(np.vstack([positive, negative]), labels)
        row = int(np.flatnonzero(detector.classes_ == name)[0])
        objects.extend(name, detector.coef_[row], float(detector.intercept_[row]))
        counter[name] = len(negative)
    prior = model.action_prior
    if prior is not None and len(prior) < len(objects.classes_):  # new classes weigh every action 1
        prior = np.vstack([prior, np.ones((len(objects.classes_) - len(prior), prior.shape[1]))])
    return replace(model, objects=objects, action_prior=prior), Taught(named, counter)
