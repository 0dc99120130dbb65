"""Hypotheses -> Recognition: object labels, the hand's action and the acted-on object.

Objects: SIFT at the patch centre plus the hypothesis's height, size and aspect (as radial-basis
bumps), one-vs-rest linear SVMs over the object classes. Action: the hand's kinematics from
``ActionTracker`` and the one-hot class of the object it acts on (accumulated over the frames the
tracker follows it, which also names that hypothesis), a random forest over the actions and
idle, its shares weighed by the action prior of the target's class (learned: how often each
action was done on that class in training). No hand means idle with no target. Per-stream state (the tracker) is keyed by ``frame_id``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from procmem.core.actions import EXTRA, FEATURE_VERSION, ActionTracker, metric_size
from procmem.core.classifiers import Forest, LinearOvR
from procmem.core.descriptors import DIM, PATCH, sift_at_centre
from procmem.core.hypotheses import Hypotheses, Hypothesis
from procmem.core.tasks import IDLE


@dataclass(frozen=True, slots=True)
class PerceptionModel:
    """The two classifiers and the feature layout they were trained on."""

    objects: LinearOvR
    actions: Forest
    action_prior: np.ndarray | None = None
    """(object classes, action classes) weights in [0, 1] of each action given the target's class
    (``action_prior``); None weighs every action 1."""
    feature_version: int = FEATURE_VERSION
    training_config: str = ""
    """The training set's config (JSON) the model was trained from, when it was rendered."""

    def to_arrays(self) -> dict[str, np.ndarray]:
        prior = self.action_prior
        if prior is None:
            prior = np.ones((len(self.objects.classes_), len(self.actions.classes_)))
        return {
            "feature_version": np.asarray(self.feature_version),
            **self.objects.to_arrays("objects"),
            **self.actions.to_arrays("actions"),
            "actions_prior": np.asarray(prior, np.float64),
            "training_config": np.asarray(self.training_config),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> PerceptionModel:
        version = int(arrays["feature_version"])
        if version != FEATURE_VERSION:
            raise ValueError(f"feature version {version}, this code computes version {FEATURE_VERSION}")
        objects, actions = LinearOvR.from_arrays(arrays, "objects"), Forest.from_arrays(arrays, "actions")
        prior = np.asarray(arrays["actions_prior"], np.float64)
        config = str(arrays["training_config"]) if "training_config" in arrays else ""
        model = cls(objects, actions, prior, version, config)
        n_obj, n_act = model.objects.coef_.shape[1], model.actions.n_features_in_
        if n_obj != OBJECT_DIM or not action_dim(1) <= n_act <= action_dim(len(model.objects.classes_)):
            raise ValueError(f"weights of {n_obj}/{n_act} features do not fit feature version {version}")
        if prior.shape != (len(objects.classes_), len(actions.classes_)):
            raise ValueError(f"action prior of shape {prior.shape} does not fit the classes")
        return model


HEIGHT_CENTRES = np.arange(0.0, 0.27, 0.02)
"""Metres above the table: radial-basis bumps make the height usable by a linear classifier."""
SIZE_CENTRES = np.arange(-3.5, -0.9, 0.25)
"""log of the box's metric size (sqrt(area) * depth / focal length at 320 px width)."""
ASPECT_CENTRES = np.arange(-1.25, 1.3, 0.25)
"""log(box width / box height)."""
OBJECT_DIM = DIM + len(HEIGHT_CENTRES) + len(SIZE_CENTRES) + len(ASPECT_CENTRES)


def rbf(values: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(n, len(centres)) Gaussian bumps one centre spacing wide."""
    width = float(centres[1] - centres[0])
    return np.exp(-0.5 * ((np.asarray(values, np.float64)[:, None] - centres[None, :]) / width) ** 2)


def geometry(objects: list[Hypothesis], image_width: int) -> np.ndarray:
    """Height above the table, metric size and aspect ratio of each hypothesis, as bumps.

    The paper classifies SIFT alone; these measurably separate objects that look alike in a
    32x32 grey patch (a box and a dish, a cup and a bottle) and cost nothing.
    """
    if not objects:
        return np.zeros((0, OBJECT_DIM - DIM))
    height = np.array([o.height for o in objects])
    size = np.array([metric_size(o, image_width) for o in objects])
    aspect = np.log([max(o.box[2], 1) / max(o.box[3], 1) for o in objects])
    return np.hstack(
        [rbf(height, HEIGHT_CENTRES), rbf(np.log(size), SIZE_CENTRES), rbf(aspect, ASPECT_CENTRES)]
    )


def object_features(objects: list[Hypothesis], image_width: int) -> np.ndarray:
    """(n, OBJECT_DIM): each hypothesis's SIFT and its geometry."""
    return np.hstack([sift_at_centre(patches(objects)), geometry(objects, image_width)])


def action_dim(n_object_classes: int) -> int:
    """Length of the action feature: kinematics, target class one-hot."""
    return EXTRA + n_object_classes


def patches(hyps: list[Hypothesis]) -> np.ndarray:
    """(n, PATCH, PATCH) uint8: the hypotheses' grey patches."""
    return np.stack([h.patch for h in hyps]) if hyps else np.zeros((0, PATCH, PATCH), np.uint8)


IDLE_MARGIN = 0.05
"""An action is named only when the forest's share of votes for it (times the action prior)
beats idle's by this much; chosen by measurement (docs/perception.md, "Idle margin")."""


@dataclass(frozen=True, slots=True)
class FrameFeatures:
    """What recognition computes from one Hypotheses message, before the action classifier."""

    objects: np.ndarray
    object_scores: np.ndarray
    object_labels: list[str]
    target: int | None
    target_class: int | None
    action: np.ndarray | None


def frame_features(
    model_objects: LinearOvR, tracker: ActionTracker, hyps: Hypotheses, known: int | None = None
) -> FrameFeatures:
    """Object descriptors and labels, the target, and the action feature (None without a hand).

    ``known``: how many of the classes (the first) the action classifier was trained on; a class
    taught later (``procmem teach``) is one it never saw acted on, and its one-hot stays zero."""
    hand = hyps.hand
    obj_desc = object_features(hyps.objects, hyps.width)
    scores = (
        model_objects.decision_function(obj_desc)
        if len(obj_desc)
        else np.zeros((0, len(model_objects.classes_)))
    )
    labels = [str(model_objects.classes_[k]) for k in np.argmax(scores, axis=1)] if len(obj_desc) else []
    target = tracker.choose_target(hyps)
    onehot = np.zeros(len(model_objects.classes_) if known is None else known)
    k = None
    if target is not None:
        k = tracker.target_label(scores[target])
        labels[target] = str(model_objects.classes_[k])
        if k < len(onehot):
            onehot[k] = 1.0
    kin = tracker.features(hyps, target)
    action = np.concatenate([kin, onehot]) if hand is not None and kin is not None else None
    return FrameFeatures(obj_desc, scores, labels, target, k, action)


@dataclass(frozen=True, slots=True)
class Recognition:
    """One frame recognised: each hypothesis's class and SVM score, the hand's action, its target."""

    labels: list[str]
    scores: list[float]
    action: str
    """One of the ACTIONS, or IDLE."""
    action_score: float
    target: int | None
    """Index in ``labels`` of the object acted on; None when idle."""


class Recognizer:
    """Stateful per stream (``frame_id``); ``observe`` recognises each frame's hypotheses.

    A frame whose stamp is not after its stream's previous one (seq still increasing: a camera
    clock stepping back) is bad input: counted in ``dropped``, its objects labelled but its
    action idle, and the stream's history left as it was, so no speed is computed from it."""

    def __init__(self, model: PerceptionModel) -> None:
        self.model = model
        self._trackers: dict[str, ActionTracker] = {}
        self._object_index = {str(c): i for i, c in enumerate(model.objects.classes_)}
        self._known = model.actions.n_features_in_ - EXTRA
        self._idle_bonus = IDLE_MARGIN * (model.actions.classes_ == IDLE)
        self.dropped: Counter[str] = Counter()

    def observe(self, hyps: Hypotheses) -> Recognition:
        tracker = self._trackers.setdefault(hyps.frame_id, ActionTracker())
        last = tracker.last_stamp_ns
        if last is not None and hyps.seq > tracker.last_seq and hyps.stamp_ns <= last:
            self.dropped["stamp_backwards"] += 1
            return self._labels_only(hyps)
        f = frame_features(self.model.objects, tracker, hyps, self._known)
        scores = [
            float(f.object_scores[i][self._object_index[label]]) for i, label in enumerate(f.object_labels)
        ]
        action, score, target = IDLE, 0.0, None
        if f.action is not None:
            values = self.model.actions.decision_function(f.action[None, :])[0]
            if self.model.action_prior is not None and f.target_class is not None:
                values = values * self.model.action_prior[f.target_class]
            values = values + self._idle_bonus
            k = int(np.argmax(values))
            action, score = str(self.model.actions.classes_[k]), float(values[k])
            target = f.target if action != IDLE else None
        tracker.note_action(action, hyps.stamp_ns)
        return Recognition(f.object_labels, scores, action, score, target)

    def _labels_only(self, hyps: Hypotheses) -> Recognition:
        """Each hypothesis's own class, no action: for a frame the history cannot take."""
        desc = object_features(hyps.objects, hyps.width)
        rows = self.model.objects.decision_function(desc) if len(desc) else np.zeros((0, 1))
        best = [int(np.argmax(row)) for row in rows]
        labels = [str(self.model.objects.classes_[k]) for k in best]
        return Recognition(
            labels, [float(row[k]) for row, k in zip(rows, best, strict=True)], IDLE, 0.0, None
        )
