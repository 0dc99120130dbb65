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
from typing import Any

from procmem import bus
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

    def handle(self, key: str, msg: Any) -> list[Output]:
        if not isinstance(msg, messages.Hypotheses):
            return []
        return [(keys.OBSERVATION, observation(msg, self.recognizer.observe(core_hypotheses(msg))))]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="procmem run recognition",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--model", metavar="NPZ", help="perception model (default: the bundled one)")
    bus.add_bus_args(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    cfg = bus.bus_config_from_args(args)

    def build() -> RecognitionService:
        from procmem.persistence.models import DEFAULT_MODEL, load_model

        return RecognitionService(load_model(args.model or DEFAULT_MODEL))

    return bus.run_service(build, cfg)
