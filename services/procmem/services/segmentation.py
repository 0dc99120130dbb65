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
from typing import Any

from procmem import bus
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

    def handle(self, key: str, msg: Any) -> list[Output]:
        if not isinstance(msg, messages.Frame):
            return []
        hyps, _ = segment_frame(msg, self.params, self.skin)
        return [(keys.HYPOTHESES, hyps)]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="procmem run segmentation",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--skin",
        choices=("rule", "histogram"),
        default="rule",
        help="skin detector: the YCrCb rule (default) or the bundled UCI colour histogram",
    )
    p.add_argument("--skin-model", metavar="NPZ", help="skin histogram file (implies --skin histogram)")
    bus.add_bus_args(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    cfg = bus.bus_config_from_args(args)

    def build() -> SegmentationService:
        from procmem.persistence.models import DEFAULT_SKIN, load_skin

        skin = None
        if args.skin_model or args.skin == "histogram":
            skin = load_skin(args.skin_model or DEFAULT_SKIN)
        return SegmentationService(skin=skin)

    return bus.run_service(build, cfg)
