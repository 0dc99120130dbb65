"""Core recognition -> Observation message, and an Observation -> the label voting counts."""

from __future__ import annotations

from procmem.core.recognizer import Recognition
from procmem.core.voting import Label
from procmem.errors import SchemaError
from procmem.wire import messages


def observation(hyps: messages.Hypotheses, rec: Recognition) -> messages.Observation:
    """The Observation of the frame ``hyps`` describes, from its recognition."""
    return messages.Observation(
        seq=hyps.seq,
        stamp_ns=hyps.stamp_ns,
        frame_id=hyps.frame_id,
        objects=[
            messages.ObjectLabel(label=label, score=score, box=list(h.box))
            for label, score, h in zip(rec.labels, rec.scores, hyps.objects, strict=True)
        ],
        action=rec.action,
        action_score=rec.action_score,
        target=rec.target,
    )


def observed_label(obs: messages.Observation) -> Label:
    """A frame's (object, action), or None (idle) when the hand does nothing or acts on nothing."""
    if obs.action == messages.IDLE or obs.target is None:
        return None
    if not 0 <= obs.target < len(obs.objects):
        raise SchemaError(
            "Observation", f"target {obs.target} outside objects[{len(obs.objects)}]", "bad_target"
        )
    if obs.action not in messages.ACTIONS:
        raise SchemaError("Observation", f"unknown action {obs.action!r}", "bad_action")
    return (obs.objects[obs.target].label, obs.action)
