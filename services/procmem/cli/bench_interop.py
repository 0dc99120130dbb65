"""``procmem bench interop``: what Foxglove twins and ROS 2 messages cost per frame, as ratios.

Renders one scenario at each size (in memory), then per frame, in this order: decodes the
Frame's msgpack (the baseline every subscriber pays), makes its Foxglove twins (colour, depth,
calibration: what ``procmem view`` and ``export foxglove`` add), CDR-encodes its ROS 2 colour
and depth Images (``export ros2``) and decodes the colour one again (``import rosbag2``). Medians
of wall time, each with its ratio to the decode in the same run. Needs both extras.

Examples::

    procmem bench interop
    procmem bench interop --frames 60 --size 640x480 --json
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "interop",
        help="Foxglove twin and ROS 2 CDR costs per frame, against decoding the frame",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--scenario", default="pour-bottle", help="scenario rendered (default pour-bottle)")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--frames", type=int, default=90, help="frames timed per size")
    p.add_argument("--size", action="append", choices=("320x240", "640x480"), help="default: both")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json
    import statistics
    import time

    import cv2

    from procmem.adapters.sim import sim_frame
    from procmem.core.sim import SimConfig, Simulation
    from procmem.interop import require, ros2
    from procmem.interop.twins import Twins
    from procmem.wire import codec, keys

    cv2.setNumThreads(1)
    dynamic = require("mcap_ros2._dynamic")
    encode = dynamic.serialize_dynamic(ros2.IMAGE, ros2.definition(ros2.IMAGE))[ros2.IMAGE]
    decode = dynamic.generate_dynamic(ros2.IMAGE, ros2.definition(ros2.IMAGE))[ros2.IMAGE]
    key = keys.FRAME.key(keys.DEFAULT_NAMESPACE)
    results: dict[str, dict[str, float]] = {}
    for size in args.size or ["320x240", "640x480"]:
        w, h = (int(v) for v in size.split("x"))
        sim = Simulation(SimConfig(args.scenario, args.seed, w, h, fps=30.0, distractors=1))
        payloads = [codec.encode(sim_frame(sim, i % len(sim))[0]) for i in range(args.frames)]
        twins = Twins()
        times: dict[str, list[float]] = {"decode": [], "twins": [], "ros2_encode": [], "ros2_decode": []}
        for payload, encoding in payloads:
            t0 = time.perf_counter()
            frame = codec.decode(payload, encoding)
            t1 = time.perf_counter()
            twins.of(key, frame, frame.stamp_ns)
            t2 = time.perf_counter()
            colour = encode(ros2.colour_image(frame))
            encode(ros2.depth_image(frame))
            t3 = time.perf_counter()
            decode(colour)
            t4 = time.perf_counter()
            for name, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
                times[name].append(dt)
        med = {name: statistics.median(v) * 1e3 for name, v in times.items()}
        results[size] = {**{f"{k}_ms": round(v, 4) for k, v in med.items()}}
        results[size].update(
            {f"{k}_ratio": round(v / med["decode"], 2) for k, v in med.items() if k != "decode"}
        )
    if args.json:
        print(json.dumps(results, indent=1))
        return 0
    for size, r in results.items():
        print(
            f"{size}: decode {r['decode_ms']:.3f} ms; twins {r['twins_ms']:.3f} ms ({r['twins_ratio']}x); "
            f"ROS 2 encode colour+depth {r['ros2_encode_ms']:.3f} ms ({r['ros2_encode_ratio']}x); "
            f"ROS 2 decode colour {r['ros2_decode_ms']:.3f} ms ({r['ros2_decode_ratio']}x)"
        )
    return 0
