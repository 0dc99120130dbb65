"""``procmem run recognition``: Hypotheses in, Observation (object labels, action, target) out.

Examples::

    procmem run recognition                          # the bundled model
    procmem run recognition --model my-model.npz     # a model from ``procmem train``

The model is loaded before the service goes alive: a missing or mismatched file is a one-line
error and exit status 1. Per-stream state (the hand's previous positions, for its speed) is
forgotten whenever a stream's frame seq goes backwards.
"""

from __future__ import annotations

import argparse

from procmem.adapters.hypotheses import core_hypotheses
from procmem.adapters.observations import observation
from procmem.core.recognizer import PerceptionModel, Recognizer
from procmem.services.service import Output, Service
from procmem.wire import keys, messages


class RecognitionService(Service):
    name = "recognition"
    inputs = (keys.HYPOTHESES.suffix,)
    outputs = (keys.OBSERVATION,)

    def __init__(self, model: PerceptionModel) -> None:
        self.recognizer = Recognizer(model)

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--model", metavar="NPZ", help="perception model (default: $PROCMEM_MODEL, else the bundled one)"
        )

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RecognitionService:
        from procmem import settings
        from procmem.persistence.models import DEFAULT_MODEL, load_model

        return cls(load_model(settings.model(args.model) or DEFAULT_MODEL))

    def handle(self, key: str, msg: messages.Hypotheses) -> list[Output]:
        return [(keys.OBSERVATION, observation(msg, self.recognizer.observe(core_hypotheses(msg))))]


SERVICE = RecognitionService
