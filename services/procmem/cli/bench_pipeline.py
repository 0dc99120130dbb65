"""``procmem bench pipeline``: the five processes against the same code in one process.

Measured in one run, on a free loopback port, with the services of compose.yaml:

* lockstep throughput, frames/s from frame in to observation out (``replay --lockstep``,
  acknowledged by recognition), at 320x240 and 640x480, against the same frames through the same
  SegmentationService and RecognitionService objects in this process on one core (the baseline); the ratio
  shows what the processes buy on two cores;
* where the time goes: the CPU time (user + system, every thread, from ``/proc/<pid>/stat``) each
  process spends per frame during the measured lockstep pass (``replay`` is this process), the
  stage costs in one process, and the frames/s those costs allow at best;
* live mode: a capture process plays a 30 fps recording as a camera (``--qos live``); latency from
  each frame's capture stamp to its Observation, and to an Execution from the stamp of its last
  frame (that includes the voter's end-of-execution delay), p50/p99; frames lost on the way;
* resident memory (VmRSS) of every service at the end of the live run (``--live-s``; 300 s by
  default, a long enough run for the heap to settle);
* with ``--secure``: the same lockstep pass through a second pipeline on a secured bus (mutual TLS
  and the ACL of ``procmem certs``), and its frames/s as a ratio to the plain bus in the same run.

Examples::

    procmem bench pipeline --live-s 30
    procmem bench pipeline --live-s 0               # throughput and CPU only
    procmem bench pipeline --live-s 0 --mode peer   # services as Zenoh peers (docs/bus.md)
    procmem bench pipeline --json
    procmem bench pipeline --live-s 0 --secure      # what TLS costs, against plain TCP in the same run
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

SIZES = ((320, 240), (640, 480))
TLS_PAIRS = 3
"""Alternating (plain, secured) lockstep passes per size with ``--secure``."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "pipeline",
        help="end-to-end throughput, live latency and memory of the processes",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--compose", "-f", type=Path, default=Path("compose.yaml"), help="compose file")
    p.add_argument("--window", type=int, default=8, help="lockstep window W (default 8)")
    p.add_argument(
        "--live-s", type=float, default=300.0, help="seconds of the live run (default 300; 0 skips it)"
    )
    p.add_argument(
        "--mode",
        choices=("client", "peer"),
        default="client",
        help="Zenoh mode of the services (peer: they link directly; the replayer stays a client)",
    )
    p.add_argument(
        "--secure", action="store_true", help="also through a secured bus (mTLS + ACL): the cost of TLS"
    )
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=run)


def percentile(values: list[float], q: float) -> float:
    """Nearest-rank percentile (``nan`` for no values)."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))] if ordered else float("nan")


def render(folder: Path, width: int, height: int) -> Path:
    """The same demonstration at this size, 30 fps."""
    from procmem.cli.sim import write_simulation
    from procmem.core.sim import SimConfig

    path = folder / f"bench-{width}x{height}.mcap"
    write_simulation(SimConfig(scenario="pour-bottle", seed=7, width=width, height=height, fps=30.0), path)
    return path


def cpu_s(pid: int) -> float:
    """CPU seconds (user + system, all threads) a process has used so far; nan once it is gone."""
    import os

    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def in_process(path: Path) -> dict[str, float]:
    """Segmentation + recognition called directly in this process (one core): frames/s, ms/frame.

    ``decode_ms`` is what decoding the frame's payload costs (the baseline starts from decoded
    frames; each pipeline stage decodes its input).
    """
    from procmem.persistence.models import load_model
    from procmem.recording.reader import open_recording
    from procmem.services.recognition import RecognitionService
    from procmem.services.segmentation import SegmentationService
    from procmem.wire import codec, keys

    payloads = [(m.payload, m.encoding) for m in open_recording(path).messages() if m.key.endswith("/frame")]
    t0 = time.perf_counter()
    frames = [codec.decode(payload, encoding) for payload, encoding in payloads]
    decode_s = time.perf_counter() - t0
    seg, rec = SegmentationService(), RecognitionService(load_model())
    seg_s = rec_s = 0.0
    began = time.perf_counter()
    for frame in frames:
        t0 = time.perf_counter()
        outs = seg.handle(keys.FRAME.suffix, frame)
        t1 = time.perf_counter()
        for _, hyps in outs:
            rec.handle(keys.HYPOTHESES.suffix, hyps)
        seg_s, rec_s = seg_s + t1 - t0, rec_s + time.perf_counter() - t1
    fps = len(frames) / (time.perf_counter() - began)
    n = len(frames)
    return {
        "fps": fps,
        "segmentation_ms": 1e3 * seg_s / n,
        "recognition_ms": 1e3 * rec_s / n,
        "decode_ms": 1e3 * decode_s / n,
    }


@contextlib.contextmanager
def _launched(
    compose: Path, folder: Path, qos: str, mode: str, secure: Path | None = None
) -> Iterator[tuple[Any, int]]:
    """Router, memory, voting, recognition and segmentation from ``compose`` on a free port."""

    from procmem.launcher import Launcher
    from procmem.settings import free_port, launch_environment
    from procmem.workflows.demo import pipeline_env

    port = free_port()
    env = {**pipeline_env(port, folder / f"memory-{port}.sqlite3", qos=qos), "PROCMEM_MODE": mode}
    env = launch_environment(env, secure=str(secure) if secure else None)
    with (
        open(folder / f"services-{port}.log", "w") as log,
        Launcher(compose, services=["segmentation"], env=env, output=log, timeout_s=120) as launcher,
    ):
        yield launcher, port


@contextlib.contextmanager
def _pipeline(
    compose: Path, folder: Path, window: int, mode: str, secure: Path | None = None
) -> Iterator[Callable[[Path], dict[str, Any]]]:
    """A pipeline, and a function measuring one lockstep pass of a recording through it.

    The pass is acknowledged by recognition; its figures are frames/s and each process's CPU time
    per frame (``replay`` is this process: reading the file, publishing, waiting for acks).
    ``secure``: on a bus secured with that ``procmem certs`` folder (this process replays as the
    camera's identity).
    """
    import os

    from procmem.bus import Bus, BusConfig
    from procmem.recording.replay import ReplayOptions, replay

    protocol, folder_name = ("tls", str(secure)) if secure else ("tcp", None)
    with (
        _launched(compose, folder, "deterministic", mode, secure) as (launcher, port),
        Bus(BusConfig(connect=(f"{protocol}/127.0.0.1:{port}",), secure=folder_name), "replay") as bus,
    ):
        pids = {name: st.pid for name, st in launcher.status().items() if st.pid}
        pids["replay"] = os.getpid()
        opts = ReplayOptions(rate=0.0, lockstep=True, window=window, keys=("frame",), ack_from="recognition")

        def measure(path: Path) -> dict[str, Any]:
            before = {name: cpu_s(pid) for name, pid in pids.items()}
            stats = replay(bus, [path], opts)
            cpu = {name: 1e3 * (cpu_s(pid) - before[name]) / stats.frames for name, pid in pids.items()}
            return {"fps": stats.frames / stats.seconds, "cpu_ms_per_frame": cpu}

        yield measure


def lockstep_fps(
    compose: Path, paths: list[Path], folder: Path, window: int, mode: str
) -> dict[str, dict[str, Any]]:
    """One measured lockstep pass per recording, after a warm-up pass (caches, publishers, models)."""
    out = {}
    with _pipeline(compose, folder, window, mode) as measure:
        for path in paths:
            measure(path)
            out[path.stem] = measure(path)
    return out


def tls_cost(
    compose: Path, paths: list[Path], folder: Path, window: int, mode: str, pairs: int = TLS_PAIRS
) -> dict[str, dict[str, list[float]]]:
    """A plain and a secured pipeline side by side, passes alternating, so both see the same load."""
    out = {}
    with (
        _pipeline(compose, folder, window, mode) as plain,
        _pipeline(compose, folder, window, mode, certs(folder)) as secured,
    ):
        for path in paths:
            plain(path), secured(path)  # warm-up
            runs = [(plain(path), secured(path)) for _ in range(pairs)]
            out[path.stem] = {
                "plain_fps": [p["fps"] for p, _ in runs],
                "secure_fps": [t["fps"] for _, t in runs],
                "ratio": [t["fps"] / p["fps"] for p, t in runs],
                "plain_cpu_ms": [sum(p["cpu_ms_per_frame"].values()) for p, _ in runs],
                "secure_cpu_ms": [sum(t["cpu_ms_per_frame"].values()) for _, t in runs],
            }
    return out


def _spread(values: list[float], fmt: str) -> str:
    return f"{statistics.median(values):{fmt}} ({min(values):{fmt}}-{max(values):{fmt}})"


def certs(folder: Path) -> Path:
    """A fresh ``procmem certs`` folder for the secured pipeline."""
    from procmem.secure.config import write_deployment

    write_deployment(folder / "certs")
    return folder / "certs"


def live(compose: Path, path: Path, folder: Path, seconds: float, mode: str) -> dict[str, Any]:
    """A capture process plays ``path`` as a 30 fps camera in a loop; latencies, losses, RSS."""
    import subprocess
    import sys

    from procmem.bus import Bus, BusConfig, Inbox
    from procmem.wire import codec, keys

    obs_ms: list[float] = []
    exe_ms: list[float] = []
    seqs: list[int] = []
    with _launched(compose, folder, "live", mode) as (launcher, port):
        endpoint = f"tcp/127.0.0.1:{port}"
        inbox = Inbox()
        with Bus(BusConfig(connect=(endpoint,)), "bench") as bus:
            bus.subscribe([keys.OBSERVATION.key("default"), keys.EXECUTION.key("default")], inbox)
            capture = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "procmem",
                    "run",
                    "capture",
                    "--source",
                    f"mcap:{path}",
                    "--loop",
                    "--qos",
                    "live",
                    "-e",
                    endpoint,
                    "--mode",
                    mode,
                ],
                stderr=subprocess.PIPE,
                text=True,
            )
            with capture:
                deadline = time.monotonic() + seconds
                while time.monotonic() < deadline:
                    item = inbox.get(timeout=0.2)
                    if item is None:
                        continue
                    now = time.time_ns()
                    msg = codec.decode(item[1], item[2])
                    if item[0].endswith("/observation"):
                        obs_ms.append((now - msg.stamp_ns) / 1e6)
                        seqs.append(msg.seq)
                    else:
                        exe_ms.append((now - msg.last_stamp_ns) / 1e6)
                rss = {name: _rss_mb(st.pid) for name, st in launcher.status().items() if st.pid}
                rss["capture"] = _rss_mb(capture.pid)
                capture.terminate()
                _, err = capture.communicate(timeout=10)
    restarts = [i for i in range(1, len(seqs)) if seqs[i] < seqs[i - 1]]
    lost = sum(b - a - 1 for a, b in zip(seqs, seqs[1:], strict=False) if b > a)
    stats_line = next((ln for ln in reversed(err.splitlines()) if "stopped after" in ln), "")
    return {
        "seconds": seconds,
        "observations": len(obs_ms),
        "executions": len(exe_ms),
        "observation_ms": {"p50": percentile(obs_ms, 0.5), "p99": percentile(obs_ms, 0.99)},
        "execution_ms": {"p50": percentile(exe_ms, 0.5), "p99": percentile(exe_ms, 0.99)},
        "frames_lost_in_pipeline": lost,
        "seq_restarts": len(restarts),
        "capture": stats_line.split("capture: ")[-1],
        "rss_mb": rss,
    }


def _rss_mb(pid: int | None) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def bounds(cpu_ms: dict[str, float]) -> dict[str, Any]:
    """Frames/s the CPU costs allow: the busiest process alone on a core; all processes on every core.

    A lockstep pipeline cannot beat either; the gap to the measured figure is waiting (acks, other
    jobs on the machine).
    """
    import os

    busiest = max(cpu_ms, key=lambda name: cpu_ms[name])
    cores = os.cpu_count() or 1
    return {
        "busiest": busiest,
        "busiest_fps": 1e3 / cpu_ms[busiest],
        "cores": cores,
        "cores_fps": 1e3 * cores / sum(cpu_ms.values()),
    }


def run(args: argparse.Namespace) -> int:
    import tempfile

    results: dict[str, Any] = {"window": args.window, "mode": args.mode, "sizes": {}}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        paths = [render(folder, w, h) for w, h in SIZES]
        pipeline = lockstep_fps(args.compose, paths, folder, args.window, args.mode)
        secured = tls_cost(args.compose, paths, folder, args.window, args.mode) if args.secure else {}
        for (w, h), path in zip(SIZES, paths, strict=True):
            baseline = in_process(path)
            fig = pipeline[path.stem]
            results["sizes"][f"{w}x{h}"] = {
                "pipeline_fps": fig["fps"],
                "in_process_fps": baseline["fps"],
                "ratio": fig["fps"] / baseline["fps"],
                "cpu_ms_per_frame": fig["cpu_ms_per_frame"],
                "in_process_ms_per_frame": {k: v for k, v in baseline.items() if k != "fps"},
                "bound_fps": bounds(fig["cpu_ms_per_frame"]),
            }
            if secured:
                results["sizes"][f"{w}x{h}"]["secure"] = secured[path.stem]
        if args.live_s > 0:
            results["live"] = live(args.compose, paths[0], folder, args.live_s, args.mode)
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(
        f"lockstep replay (W={args.window}, {args.mode}s), frame in -> observation out, "
        "vs the same code in one process"
    )
    print(f"{'size':<9} {'pipeline fps':>13} {'in-process fps':>15} {'ratio':>6}")
    for size, fig in results["sizes"].items():
        print(f"{size:<9} {fig['pipeline_fps']:>13.1f} {fig['in_process_fps']:>15.1f} {fig['ratio']:>6.2f}")
    if args.secure:
        print(
            f"a plain and a secured (mTLS + ACL) pipeline side by side, {TLS_PAIRS} alternating pairs of "
            "passes: median (min-max)"
        )
        print(
            f"{'size':<9} {'secured/plain fps':>22} {'secured fps':>12} {'plain fps':>10} {'CPU ms/frame':>15}"
        )
        for size, fig in results["sizes"].items():
            tls = fig["secure"]
            print(
                f"{size:<9} {_spread(tls['ratio'], '.2f'):>22} {statistics.median(tls['secure_fps']):>12.1f} "
                f"{statistics.median(tls['plain_fps']):>10.1f} "
                f"{statistics.median(tls['secure_cpu_ms']):>7.2f} / {statistics.median(tls['plain_cpu_ms']):.2f}"
            )
    print("CPU ms per frame during the lockstep pass (user + system, all threads of each process)")
    names = list(next(iter(results["sizes"].values()))["cpu_ms_per_frame"])
    print(f"{'size':<9} " + " ".join(f"{n:>12}" for n in names) + f" {'total':>7} {'wall':>6}")
    for size, fig in results["sizes"].items():
        cpu = fig["cpu_ms_per_frame"]
        row = " ".join(f"{cpu[n]:>12.2f}" for n in names)
        print(f"{size:<9} {row} {sum(cpu.values()):>7.2f} {1e3 / fig['pipeline_fps']:>6.2f}")
    print("in one process, ms per frame: segmentation, recognition (and decoding a frame payload)")
    for size, fig in results["sizes"].items():
        ip = fig["in_process_ms_per_frame"]
        print(
            f"{size:<9} segmentation {ip['segmentation_ms']:.2f}  recognition {ip['recognition_ms']:.2f}"
            f"  decode {ip['decode_ms']:.2f}"
        )
    print("what those CPU costs allow (frames/s): the busiest process on a core of its own; all on the cores")
    for size, fig in results["sizes"].items():
        b = fig["bound_fps"]
        print(f"{size:<9} {b['busiest']} {b['busiest_fps']:.0f}; {b['cores']} cores {b['cores_fps']:.0f}")
    if "live" not in results:
        return 0
    lv = results["live"]
    print(
        f"live 320x240 at 30 fps for {lv['seconds']:g} s: {lv['observations']} observations, "
        f"{lv['executions']} executions, {lv['frames_lost_in_pipeline']} frames lost in the pipeline"
    )
    print(
        f"  capture -> observation  p50 {lv['observation_ms']['p50']:.1f} ms  p99 {lv['observation_ms']['p99']:.1f} ms"
    )
    print(
        f"  last frame -> execution p50 {lv['execution_ms']['p50']:.1f} ms  p99 {lv['execution_ms']['p99']:.1f} ms"
    )
    print(f"  capture: {lv['capture']}")
    print("  resident memory (MB): " + ", ".join(f"{k} {v:.0f}" for k, v in lv["rss_mb"].items()))
    return 0
