"""``procmem bench perception``: per-frame time of segmentation and recognition on one core.

Frames are rendered up front by the simulator (scenario ``random`` by default) at each size;
then every frame goes through the segmentation service's ``handle`` (Frame -> Hypotheses, the
decode-free per-frame work) and the recognition service's ``handle`` (Hypotheses ->
Observation) with the bundled model, cycling through the frames so caches are not kept warm by
one image. Printed: median and p99 wall time per stage and size, and this process's median CPU
time (wall and CPU differ when other processes share the cores). cv2 and BLAS use one thread.

Examples::

    procmem bench perception
    procmem bench perception --frames 200 --size 320x240 --json
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "perception",
        help="segmentation and recognition ms per frame at 320x240 and 640x480",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--scenario", default="random", help="sim scenario rendered (default random)")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--frames", type=int, default=150, help="frames rendered and timed per size")
    p.add_argument("--rounds", type=int, default=2, help="passes over the frames (default 2)")
    p.add_argument("--size", action="append", choices=("320x240", "640x480"), help="default: both")
    p.add_argument("--model", metavar="NPZ", help="perception model (default: the bundled one)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    import cv2
    import numpy as np

    from procmem.adapters.sim import sim_frame
    from procmem.core.sim import SimConfig, Simulation
    from procmem.persistence.models import DEFAULT_MODEL, load_model
    from procmem.services.recognition import RecognitionService
    from procmem.services.segmentation import SegmentationService

    cv2.setNumThreads(1)
    model = load_model(args.model or DEFAULT_MODEL)
    results: dict[str, Any] = {}
    for size in args.size or ["320x240", "640x480"]:
        w, h = (int(v) for v in size.split("x"))
        sim = Simulation(SimConfig(args.scenario, args.seed, w, h, fps=15.0, distractors=2))
        frames = [sim_frame(sim, i)[0] for i in range(min(args.frames, len(sim)))]
        seg, rec = SegmentationService(), RecognitionService(model)
        times: dict[str, list[float]] = {"segmentation": [], "recognition": []}
        cpu: dict[str, list[float]] = {k: [] for k in times}
        for r in range(args.rounds + 1):
            for frame in frames:
                t0, c0 = time.perf_counter(), time.process_time()
                hyps = seg.handle("frame", frame)[0][1]
                t1, c1 = time.perf_counter(), time.process_time()
                rec.handle("hypotheses", hyps)
                t2, c2 = time.perf_counter(), time.process_time()
                if r == 0:
                    continue  # warm-up pass
                times["segmentation"].append(t1 - t0)
                times["recognition"].append(t2 - t1)
                cpu["segmentation"].append(c1 - c0)
                cpu["recognition"].append(c2 - c1)
        results[size] = {
            stage: {
                "median_ms": 1e3 * float(np.median(v)),
                "p99_ms": 1e3 * float(np.percentile(v, 99)),
                "cpu_median_ms": 1e3 * float(np.median(cpu[stage])),
                "frames": len(v),
            }
            for stage, v in times.items()
        }
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    for size, stages in results.items():
        for stage, r in stages.items():
            print(
                f"{size} {stage:<13} median {r['median_ms']:.2f} ms  p99 {r['p99_ms']:.2f} ms  "
                f"(cpu median {r['cpu_median_ms']:.2f} ms, {r['frames']} frames)"
            )
    return 0
