"""``procmem bench replay``: replay throughput (free-running and lockstep) and frame latency.

Starts its own router and a trivial acking service (separate processes, on a free loopback port),
writes synthetic RGB-D recordings (numpy noise and gradients, so zstd has real work), then
measures, per resolution: end-to-end replay throughput in messages/s and MB/s until the service
has acknowledged the last frame, free-running (``--rate 0``) and ``--lockstep`` with W=1 and
W=4; and the latency of one frame from ``put`` through the router to a subscriber (p50/p99).

Examples::

    procmem bench replay
    procmem bench replay --frames 50 --json
"""

from __future__ import annotations

import argparse
from typing import Any

SIZES = ((320, 240), (640, 480))
WINDOWS = (1, 4)


def register(sub: Any) -> None:
    p = sub.add_parser(
        "replay",
        help="replay throughput and frame latency",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--frames", type=int, default=300, help="frames per recording (default 300)")
    p.add_argument("--latency-frames", type=int, default=200, help="frames timed one by one (default 200)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=run)


def serve_sink(endpoint: str, namespace: str) -> int:
    """The benchmark's pipeline: decode each frame, acknowledge it (run in its own process)."""
    from procmem.bus import BusConfig, serve, stop_on_signals
    from procmem.services.service import Service

    class Sink(Service):
        name = "sink"
        inputs = ("frame",)

        def handle(self, key: str, msg: Any) -> list[Any]:
            return []

    serve(Sink(), BusConfig(connect=(endpoint,), namespace=namespace), stop_on_signals())
    return 0


def synthetic_recording(path: Any, width: int, height: int, frames: int) -> int:
    """A recording of ``frames`` RGB-D frames; returns its payload bytes."""
    import numpy as np

    from procmem.adapters.frames import make_frame
    from procmem.recording.writer import RecordingWriter
    from procmem.wire import codec

    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:height, 0:width]
    base = np.stack([xx * 255 // width, yy * 255 // height, (xx + yy) * 127 // (width + height)], -1)
    total = 0
    with RecordingWriter(path) as writer:
        for i in range(frames):
            bgr = (base + rng.integers(0, 24, base.shape)).clip(0, 255).astype(np.uint8)
            depth = (800 + yy * 2 + rng.integers(0, 8, yy.shape)).astype(np.uint16)
            stamp = 1_700_000_000_000_000_000 + i * 33_333_333
            frame = make_frame(
                seq=i, stamp_ns=stamp, bgr=bgr, depth=depth, depth_scale=1000.0,
                fx=width * 0.9, fy=width * 0.9, cx=width / 2 - 0.5, cy=height / 2 - 0.5,
            )  # fmt: skip
            writer.write_message("procmem/default/frame", frame, log_time_ns=stamp)
            total += len(codec.encode(frame)[0])
    return total


def _throughput(bus: Any, path: Any, lockstep: bool, window: int, frames: int) -> dict[str, float]:
    """Replay ``path`` once; time until the sink acknowledged its last frame."""
    import threading
    import time

    from procmem.recording.replay import ReplayOptions, replay
    from procmem.wire import codec, keys
    from procmem.wire.messages import Ack

    done = threading.Event()

    def on_ack(key: str, payload: bytes, encoding: str) -> None:
        ack = codec.decode(payload, encoding, expected=Ack)
        if ack.frame_seq == frames - 1:
            done.set()

    sub = bus.listen(keys.ack_key(bus.cfg.namespace, "sink"), on_ack)
    options = ReplayOptions(rate=0, lockstep=lockstep, window=window, ack_from="sink" if lockstep else None)
    began = time.perf_counter()
    stats = replay(bus, [path], options)
    if not done.wait(120):
        raise TimeoutError("the sink never acknowledged the last frame")
    seconds = time.perf_counter() - began
    sub.undeclare()
    return {
        "msgs_per_s": stats.messages / seconds,
        "mb_per_s": stats.bytes / seconds / 1e6,
        "seconds": seconds,
    }


def _latency(endpoint: str, width: int, height: int, n: int) -> dict[str, float]:
    """One frame at a time, publisher -> router -> subscriber (two sessions, one clock)."""
    import threading
    import time

    import numpy as np

    from procmem.adapters.frames import make_frame
    from procmem.bus import Bus, BusConfig
    from procmem.wire import codec

    rng = np.random.default_rng(1)
    bgr = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    depth = rng.integers(0, 4000, (height, width), dtype=np.uint16)
    arrived, received = threading.Event(), [0]
    cfg = BusConfig(connect=(endpoint,), namespace="latency")
    with Bus(cfg, "pub") as pub, Bus(cfg, "sub") as sub:

        def on_frame(key: str, payload: bytes, encoding: str) -> None:
            received[0] = time.perf_counter_ns()
            arrived.set()

        sub.listen(pub.key("frame"), on_frame)
        time.sleep(0.3)  # let the subscription reach the router before timing starts
        samples = []
        for i in range(n + 10):
            payload, encoding = codec.encode(
                make_frame(seq=i, stamp_ns=i, bgr=bgr, depth=depth, depth_scale=1000.0,
                           fx=300.0, fy=300.0, cx=width / 2, cy=height / 2)
            )  # fmt: skip
            arrived.clear()
            sent = time.perf_counter_ns()
            pub.put(pub.key("frame"), payload, encoding)
            if not arrived.wait(10):
                raise TimeoutError("a latency frame was lost")
            if i >= 10:  # the first frames warm up the link
                samples.append((received[0] - sent) / 1e6)
    ms = np.asarray(samples)
    return {"p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99))}


def run(args: argparse.Namespace) -> int:
    import json
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from procmem import settings
    from procmem.bus import Bus, BusConfig, wait_for
    from procmem.settings import free_port

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    env = {**settings.environment(), "PROCMEM_LOG": "warning"}
    router = subprocess.Popen([sys.executable, "-m", "procmem", "run", "router", "-l", endpoint], env=env)
    sink = None
    results: dict[str, Any] = {"frames": args.frames, "sizes": {}}
    try:
        cfg = BusConfig(connect=(endpoint,), namespace="bench")
        code = f"from procmem.cli.bench_replay import serve_sink; serve_sink({endpoint!r}, 'bench')"
        with tempfile.TemporaryDirectory() as tmp, Bus(cfg, "replay") as bus:
            sink = subprocess.Popen([sys.executable, "-c", code], env=env)
            if not wait_for(lambda: "sink" in bus.alive_services(0.5), 30):
                raise TimeoutError("the benchmark sink did not start")
            for width, height in SIZES:
                path = Path(tmp) / f"{width}x{height}.mcap"
                payload = synthetic_recording(path, width, height, args.frames)
                figures: dict[str, Any] = {"frame_mb": payload / args.frames / 1e6}
                _throughput(bus, path, False, 1, args.frames)  # warm-up: publishers, caches
                figures["free"] = _throughput(bus, path, False, 1, args.frames)
                for w in WINDOWS:
                    figures[f"lockstep_w{w}"] = _throughput(bus, path, True, w, args.frames)
                figures["latency"] = _latency(endpoint, width, height, args.latency_frames)
                results["sizes"][f"{width}x{height}"] = figures
    finally:
        for proc in (sink, router):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                proc.wait(10)
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(f"replay throughput, {args.frames} frames per run, until the last frame is acknowledged")
    print(f"{'size':<9} {'mode':<12} {'msg/s':>8} {'MB/s':>8}")
    for size, fig in results["sizes"].items():
        for mode in ("free", *(f"lockstep_w{w}" for w in WINDOWS)):
            print(f"{size:<9} {mode:<12} {fig[mode]['msgs_per_s']:>8.1f} {fig[mode]['mb_per_s']:>8.1f}")
    print("one frame through the router to a subscriber")
    for size, fig in results["sizes"].items():
        lat = fig["latency"]
        print(
            f"{size:<9} {fig['frame_mb']:.2f} MB/frame  p50 {lat['p50_ms']:.2f} ms  p99 {lat['p99_ms']:.2f} ms"
        )
    return 0
