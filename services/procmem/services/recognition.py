"""``procmem run recognition``: Hypotheses in, Observation (object labels, action, target) out.

Examples::

    procmem run recognition                          # the bundled model
    procmem run recognition --model my-model.npz     # a model from ``procmem train``

The model is loaded before the service goes alive: a missing or mismatched file is a one-line
error and exit status 1. Per-stream state (the hand's previous positions, for its speed) is
forgotten whenever a stream's frame seq goes backwards; a frame stamped before the previous one
of its stream is counted, logged once, and published with its objects labelled and action idle.

With N segmentation replicas (``--segmentation-replicas N``, which ``procmem up --scale
segmentation=N`` sets through ``$PROCMEM_SEGMENTATION_REPLICAS``) the hypotheses arrive in any
order between the replicas; recognition puts them back in frame order per stream run
(``core.ordering.FrameOrder``) before its stateful step, so its outputs are the same as with one
replica. On a live stream (not lossless) it never waits: a hypotheses older than the last one
handled is dropped and counted (``late``).
"""

from __future__ import annotations

import argparse
import logging

from procmem.adapters.hypotheses import core_hypotheses
from procmem.adapters.observations import observation
from procmem.core.ordering import FrameOrder
from procmem.core.recognizer import PerceptionModel, Recognizer
from procmem.services.service import Output, Service
from procmem.wire import keys, messages

SCALED = "segmentation"
"""The stage before recognition that may run as replicas."""
log = logging.getLogger(__name__)


class RecognitionService(Service):
    name = "recognition"
    inputs = (keys.HYPOTHESES.suffix,)
    outputs = (keys.OBSERVATION,)

    def __init__(self, model: PerceptionModel, segmentation_replicas: int = 1) -> None:
        self.recognizer = Recognizer(model)
        self.replicas = segmentation_replicas
        self._order: FrameOrder[messages.Hypotheses] | None = None
        self._run: str | None = None
        self._handled: int | None = None
        """The seq of the last hypotheses handled since the last input (None: none)."""
        self.late = 0

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--model", metavar="NPZ", help="perception model (default: $PROCMEM_MODEL, else the bundled one)"
        )
        parser.add_argument(
            "--segmentation-replicas",
            type=int,
            metavar="N",
            help="segmentation replicas whose hypotheses to put back in frame order "
            "(default: $PROCMEM_SEGMENTATION_REPLICAS, else 1)",
        )

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RecognitionService:
        from procmem import settings
        from procmem.persistence.models import DEFAULT_MODEL, load_model

        model = load_model(settings.model(args.model) or DEFAULT_MODEL)
        return cls(model, settings.replicas(SCALED, args.segmentation_replicas))

    def handle(self, key: str, msg: messages.Hypotheses) -> list[Output]:
        ready = [msg] if self.replicas == 1 else self._in_order(msg)
        self._handled = ready[-1].seq if ready else None
        return [(keys.OBSERVATION, self._observe(h)) for h in ready]

    def _observe(self, msg: messages.Hypotheses) -> messages.Observation:
        before = self.recognizer.dropped.total()
        obs = observation(msg, self.recognizer.observe(core_hypotheses(msg)))
        if before == 0 and self.recognizer.dropped.total():
            log.warning(
                "recognition: frame seq %d of %r is stamped before the previous one: its action is "
                "idle and the hand's history skips it; counting further ones",
                msg.seq,
                msg.frame_id,
            )
        return obs

    def _in_order(self, msg: messages.Hypotheses) -> list[messages.Hypotheses]:
        """The hypotheses that can be handled now, in frame order (a new order per stream run)."""
        tag = self.current
        run = tag.run if tag is not None else None
        if self._order is None or run != self._run:
            self._run = run
            self._order = FrameOrder(self.replicas, wait=tag is None or tag.lossless)
        ready = self._order.push(msg.seq, msg)
        self.late = self._order.late
        return ready

    def ack(self, key: str, msg: messages.Hypotheses) -> messages.Ack | None:
        """Progress is the last frame handled, which may trail ``msg`` while an earlier one is due."""
        return None if self._handled is None else self.make_ack(frame_seq=self._handled)

    def drops(self) -> dict[str, int]:
        return {"late": self.late} if self.late else {}

    def close(self) -> None:
        if self.recognizer.dropped:
            log.info("recognition: frames left out of the action history %s", dict(self.recognizer.dropped))


SERVICE = RecognitionService
