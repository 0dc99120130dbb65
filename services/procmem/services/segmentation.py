"""``procmem run segmentation``: frames in, Hypotheses (plane, objects, hand) out, one per frame.

Examples::

    procmem run segmentation                      # default router, namespace 'default'
    procmem run segmentation --skin histogram     # the bundled skin model: real cameras, any skin
    procmem run segmentation --namespace lab -e tcp/10.0.0.2:7447
    procmem run segmentation --replica 2/2        # every other frame (procmem up --scale segmentation=2)

A frame with all-zero depth, no table plane or inconsistent sizes still gets a Hypotheses
message, with status ``no_depth``, ``no_plane`` or ``size_mismatch`` and no regions.
"""

from __future__ import annotations

import argparse

from procmem.adapters.hypotheses import segment_frame
from procmem.core.segment import SegmentParams
from procmem.core.skin import SkinHistogram
from procmem.services.service import Output, Service
from procmem.wire import keys, messages


class SegmentationService(Service):
    name = "segmentation"
    inputs = (keys.FRAME.suffix,)
    outputs = (keys.HYPOTHESES,)

    def __init__(
        self,
        params: SegmentParams | None = None,
        skin: SkinHistogram | None = None,
        replica: tuple[int, int] = (1, 1),
    ) -> None:
        """``skin``: a skin model (the bundled one is ``--skin histogram``); None: the YCrCb box.
        ``replica`` (K, N): this process is replica K of N and takes the frames with
        ``seq % N == K - 1`` (recognition puts their hypotheses back in frame order)."""
        self.params, self.skin = params or SegmentParams(), skin
        self.replica, self.replicas = replica
        if self.replicas > 1:
            self.instance = keys.replica_name(self.name, self.replica)

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--skin",
            metavar="rule|histogram|NPZ",
            help="skin detector: the YCrCb rule, the bundled skin model (real cameras, any skin) "
            "or a skin model file (default: $PROCMEM_SKIN, else rule)",
        )
        parser.add_argument(
            "--replica",
            metavar="K/N",
            help="run as replica K of N, taking every Nth frame (default: $PROCMEM_REPLICA, else 1/1; "
            "procmem up --scale segmentation=N sets it)",
        )

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> SegmentationService:
        from procmem import settings

        return cls(skin=skin_detector(settings.skin(args.skin)), replica=settings.replica(args.replica))

    def takes(self, key: str, seq: int) -> bool:
        return seq % self.replicas == self.replica - 1

    def handle(self, key: str, msg: messages.Frame) -> list[Output]:
        if not self.takes(key, msg.seq):
            return []
        hyps, _ = segment_frame(msg, self.params, self.skin)
        return [(keys.HYPOTHESES, hyps)]

    def ack(self, key: str, msg: messages.Frame) -> messages.Ack | None:
        return super().ack(key, msg) if self.takes(key, msg.seq) else None


def skin_detector(choice: str) -> SkinHistogram | None:
    """``rule`` (None: the YCrCb box), ``histogram`` (the bundled skin model) or a model file."""
    from procmem.persistence.models import DEFAULT_SKIN, load_skin

    if choice == "rule":
        return None
    return load_skin(DEFAULT_SKIN if choice == "histogram" else choice)


SERVICE = SegmentationService
