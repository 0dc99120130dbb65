"""``procmem bench sim``: frames per second of the renderer on one core, at 320x240 and 640x480.

Reports three figures per size: ``raster`` (ray casting and shading), ``render`` (plus the
sensor model: the colour and depth images) and ``full`` (plus ground truth and Frame/GroundTruth
msgpack encoding: what ``procmem sim`` does per frame, without the file). Medians over the
frames of a scenario, after a warm-up.

Examples::

    procmem bench sim
    procmem bench sim --scenario random --frames 120 --size 320x240
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "sim",
        help="renderer frames/s at both sizes",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--scenario", default="toast-bread", help="scenario rendered (default toast-bread)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--distractors", type=int, default=2)
    p.add_argument("--frames", type=int, default=90, help="frames timed per size")
    p.add_argument("--size", action="append", choices=("320x240", "640x480"), help="default: both")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    import cv2
    import numpy as np

    from procmem import codec
    from procmem.core.sim import SimConfig, Simulation

    cv2.setNumThreads(1)
    for size in args.size or ["320x240", "640x480"]:
        w, h = (int(v) for v in size.split("x"))
        cfg = SimConfig(
            args.scenario, args.seed, w, h, fps=30.0, distractors=args.distractors, executions=None
        )
        sim = Simulation(cfg)
        seqs = [i % len(sim) for i in range(args.frames)]
        for seq in seqs[:5]:
            sim.frame(seq)
        times: dict[str, list[float]] = {"raster": [], "render": [], "full": []}
        for seq in seqs:
            t0 = time.perf_counter()
            r = sim.raster(seq)
            t1 = time.perf_counter()
            sim.sensor.colour_bgr(r.rgb, seq)
            sim.sensor.depth_mm(r.z, r.cos, seq)
            t2 = time.perf_counter()
            frame, truth = sim.frame(seq)
            codec.encode(frame)
            codec.encode(truth)
            t3 = time.perf_counter()
            times["raster"].append(t1 - t0)
            times["render"].append(t2 - t0)
            times["full"].append(t3 - t2)
        figures = "  ".join(
            f"{k} {1e3 * float(np.median(v)):.1f} ms ({1 / float(np.median(v)):.0f} fps)"
            for k, v in times.items()
        )
        print(f"{size}: {figures}  [{args.scenario}, {len(seqs)} frames]")
    return 0
