"""``procmem run segmentation``: frames in, Hypotheses (plane, objects, hand) out, one per frame.

Examples::

    procmem run segmentation                      # default router, namespace 'default'
    procmem run segmentation --skin histogram     # skin from the UCI-trained colour histogram
    procmem run segmentation --namespace lab -e tcp/10.0.0.2:7447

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

    def __init__(self, params: SegmentParams | None = None, skin: SkinHistogram | None = None) -> None:
        self.params, self.skin = params or SegmentParams(), skin

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--skin",
            choices=("rule", "histogram"),
            default="rule",
            help="skin detector: the YCrCb rule (default) or the bundled UCI colour histogram",
        )
        parser.add_argument(
            "--skin-model", metavar="NPZ", help="skin histogram file (implies --skin histogram)"
        )

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> SegmentationService:
        from procmem.persistence.models import DEFAULT_SKIN, load_skin

        skin = None
        if args.skin_model or args.skin == "histogram":
            skin = load_skin(args.skin_model or DEFAULT_SKIN)
        return cls(skin=skin)

    def handle(self, key: str, msg: messages.Frame) -> list[Output]:
        hyps, _ = segment_frame(msg, self.params, self.skin)
        return [(keys.HYPOTHESES, hyps)]


SERVICE = SegmentationService
