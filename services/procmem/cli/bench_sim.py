"""``procmem bench sim``: frames per second of the renderer on one core, at 320x240 and 640x480.

Reports three figures per size: ``raster`` (ray casting and shading), ``render`` (plus the
sensor model: the colour and depth images) and ``full`` (everything ``procmem sim`` does per
frame but the file: render, ground truth, Frame and GroundTruth msgpack encoding). Medians of
wall time over the frames of a scenario after a warm-up, with this process's CPU time beside
them (the two differ when other processes share the cores).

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

    from procmem.adapters.sim import sim_frame
    from procmem.core.sim import SimConfig, Simulation
    from procmem.wire import codec

    cv2.setNumThreads(1)
    for size in args.size or ["320x240", "640x480"]:
        w, h = (int(v) for v in size.split("x"))
        cfg = SimConfig(
            args.scenario, args.seed, w, h, fps=30.0, distractors=args.distractors, executions=None
        )
        sim = Simulation(cfg)
        seqs = [i % len(sim) for i in range(args.frames)]
        for seq in seqs[:5]:
            sim_frame(sim, seq)
        wall: dict[str, list[float]] = {"raster": [], "render": [], "full": []}
        cpu: dict[str, list[float]] = {k: [] for k in wall}
        for seq in seqs:
            marks = [(time.perf_counter(), time.process_time())]
            r = sim.raster(seq)
            marks.append((time.perf_counter(), time.process_time()))
            sim.sensor.colour_bgr(r.rgb, seq)
            sim.sensor.depth_mm(r.z, r.cos, seq)
            marks.append((time.perf_counter(), time.process_time()))
            frame, truth = sim_frame(sim, seq)
            codec.encode(frame)
            codec.encode(truth)
            marks.append((time.perf_counter(), time.process_time()))
            for which, clock in ((wall, 0), (cpu, 1)):
                which["raster"].append(marks[1][clock] - marks[0][clock])
                which["render"].append(marks[2][clock] - marks[0][clock])
                which["full"].append(marks[3][clock] - marks[2][clock])
        figures = "  ".join(
            f"{k} {1e3 * float(np.median(wall[k])):.1f} ms = {1 / float(np.median(wall[k])):.0f} fps"
            f" (cpu {1e3 * float(np.median(cpu[k])):.1f} ms)"
            for k in wall
        )
        print(f"{size}: {figures}  [{args.scenario}, {len(seqs)} frames]")
    return 0
