"""``procmem bench pipeline``: the five processes against the same code in one process.

Measured in one run, on a free loopback port, with the services of compose.yaml:

* lockstep throughput, frames/s from frame in to observation out (``replay --lockstep``,
  acknowledged by voting), at 320x240 and 640x480, against the same frames through the same
  SegmentationService and RecognitionService objects in this process on one core (the baseline); the ratio
  shows what the processes buy on two cores;
* where the time goes: the CPU time (user + system, every thread, from ``/proc/<pid>/stat``) each
  process spends per frame during the measured lockstep pass (``replay`` is this process), the
  stage costs in one process, and the frames/s those costs allow at best;
* with N segmentation replicas (``--replicas 1,2``, the default: one pipeline per count, their
  passes interleaved with the in-process ones): frames/s and the ratio for each N, against the
  scaling model's prediction for N from the first pipeline's CPU costs;
* with K cameras (``--cameras K``): one more deployment of K pipelines, one per camera in its own
  namespace, through one router (``procmem up --cameras K``), the file replayed into every camera
  at once in the same interleaved rounds: aggregate frames/s, its ratio to one process, the
  scaling model's prediction (every service K times, one router) and each camera's frames/s;
  the live run then plays K cameras (a capture each) and reports each camera's latencies and losses;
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
    procmem bench pipeline --live-s 0 --sizes 320x240 --replicas 1,2,3 --passes 5
    procmem bench pipeline --cameras 2 --live-s 60 # two cameras: aggregate frames/s, live latency each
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

from procmem.errors import InputError, TransportError

SIZES = "320x240,640x480"
PASSES = 3
TERMINAL = "voting"
"""Whose acks gate the lockstep passes: the first stage after recognition (it takes the marks)."""
REPLICAS = "1,2"
"""Interleaved (pipeline, in-process) pairs of passes per size."""
TLS_PAIRS = 3
"""Alternating (plain, secured) lockstep passes per size with ``--secure``."""
SCALED = "segmentation"
"""The stage the scaling model replicates (the heaviest)."""
MODEL_CORES = (1, 2, 4, 8)
MODEL_HOSTS = (1, 2)
MODEL_REPLICAS = (1, 2, 4)
LIVE_START_S = 120.0
"""How long the live run waits for every camera's first observation before it measures."""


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
        "--passes",
        type=int,
        default=PASSES,
        help=f"interleaved pipeline / in-process pairs of passes per size (default {PASSES})",
    )
    p.add_argument("--sizes", default=SIZES, help=f"frame sizes, comma-separated (default {SIZES})")
    p.add_argument(
        "--replicas",
        default=REPLICAS,
        help=f"segmentation replica counts to measure, one pipeline each, comma-separated (default {REPLICAS})",
    )
    p.add_argument(
        "--cameras",
        type=int,
        default=1,
        metavar="K",
        help="also K cameras through one router (procmem up --cameras K): aggregate frames/s, and the "
        "live run with K captures (default 1)",
    )
    p.add_argument(
        "--compression",
        choices=("none", "lz4", "zstd"),
        default="none",
        help="chunk compression of the rendered recordings (default none: made for replay speed)",
    )
    p.add_argument(
        "--executions",
        type=int,
        metavar="N",
        help="render only the demonstration's first N executions (default: all of them)",
    )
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


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` -> (W, H), or InputError."""
    w, sep, h = text.strip().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 1 or int(h) < 1:
        raise InputError(f"--sizes {text!r}: use WIDTHxHEIGHT, e.g. 320x240")
    return int(w), int(h)


def render(
    folder: Path, width: int, height: int, executions: int | None = None, compression: str = "none"
) -> Path:
    """The same demonstration at this size, 30 fps (uncompressed: reading it costs the replayer less)."""
    from procmem.cli.sim import write_simulation
    from procmem.core.sim import SimConfig

    path = folder / f"bench-{width}x{height}.mcap"
    cfg = SimConfig(
        scenario="pour-bottle", seed=7, width=width, height=height, fps=30.0, executions=executions
    )
    write_simulation(cfg, path, compression=compression)
    return path


def cpu_s(pid: int) -> float:
    """CPU seconds (user + system, all threads) a process has used so far; nan once it is gone."""
    import os

    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class InProcess:
    """Segmentation + recognition called directly in this process, on one core: the baseline.

    The frames are decoded once up front (each pipeline stage decodes its own input; ``decode_ms``
    says what that costs). Each ``run`` is a pass through fresh services: frames/s on the wall
    clock, and the CPU time of each stage per frame (this thread's, so the bench's own Zenoh
    threads do not count).
    """

    def __init__(self, path: Path) -> None:
        from procmem.persistence.models import load_model
        from procmem.recording.reader import open_recording
        from procmem.wire import codec

        payloads = [
            (m.payload, m.encoding) for m in open_recording(path).messages() if m.key.endswith("/frame")
        ]
        t0 = time.thread_time()
        self.frames = [codec.decode(payload, encoding) for payload, encoding in payloads]
        self.decode_ms = 1e3 * (time.thread_time() - t0) / len(self.frames)
        self.model = load_model()

    def run(self) -> dict[str, float]:
        from procmem.services.recognition import RecognitionService
        from procmem.services.segmentation import SegmentationService
        from procmem.wire import keys

        seg, rec = SegmentationService(), RecognitionService(self.model)
        seg_s = rec_s = 0.0
        began = time.perf_counter()
        for frame in self.frames:
            t0 = time.thread_time()
            outs = seg.handle(keys.FRAME.suffix, frame)
            t1 = time.thread_time()
            for _, hyps in outs:
                rec.handle(keys.HYPOTHESES.suffix, hyps)
            seg_s, rec_s = seg_s + t1 - t0, rec_s + time.thread_time() - t1
        n = len(self.frames)
        return {
            "fps": n / (time.perf_counter() - began),
            "segmentation_ms": 1e3 * seg_s / n,
            "recognition_ms": 1e3 * rec_s / n,
        }


@contextlib.contextmanager
def _launched(
    compose: Path,
    folder: Path,
    qos: str,
    mode: str,
    secure: Path | None = None,
    replicas: int = 1,
    cameras: int = 1,
) -> Iterator[tuple[Any, int]]:
    """Router, memory, voting, recognition and segmentation (``replicas`` of it) from ``compose``
    on a free port; with ``cameras`` > 1, those services once per camera (``procmem up --cameras``)."""

    from procmem.launcher import Launcher, parse_cameras
    from procmem.settings import free_port, launch_environment
    from procmem.workflows.demo import pipeline_env

    port = free_port()
    env = {**pipeline_env(port, folder / f"memory-{port}.sqlite3", qos=qos), "PROCMEM_MODE": mode}
    env = launch_environment(env, secure=str(secure) if secure else None)
    with (
        open(folder / f"services-{port}.log", "w") as log,
        Launcher(
            compose,
            services=[SCALED],
            env=env,
            output=log,
            timeout_s=120,
            scale={SCALED: replicas},
            cameras=parse_cameras(cameras, []) if cameras > 1 else (),
        ) as launcher,
    ):
        yield launcher, port


def namespaces(cameras: int) -> list[str]:
    """The key namespaces of ``cameras`` cameras' pipelines (one camera: the default namespace)."""
    from procmem.launcher import parse_cameras
    from procmem.wire import keys

    return [c.namespace for c in parse_cameras(cameras, [])] if cameras > 1 else [keys.DEFAULT_NAMESPACE]


@contextlib.contextmanager
def _pipeline(
    compose: Path,
    folder: Path,
    window: int,
    mode: str,
    secure: Path | None = None,
    replicas: int = 1,
    cameras: int = 1,
) -> Iterator[Callable[[Path], dict[str, Any]]]:
    """A pipeline, and a function measuring one lockstep pass of a recording through it.

    The pass (the frames and the demonstration marks: each pass is a stream of its own, which
    voting starts afresh at its first mark) is acknowledged by voting; its figures are frames/s and each process's CPU time
    per frame (``replay`` is this process: reading the file, publishing, waiting for acks), summed
    per stage over a scaled stage's replicas.
    ``secure``: on a bus secured with that ``procmem certs`` folder (this process replays as the
    camera's identity). ``cameras`` > 1: one pipeline per camera through one router, the file
    replayed into every camera's namespace at once (a thread each); frames/s is then the
    aggregate (every camera's frames over the wall time of the slowest), CPU per frame per
    frame of any camera, and ``camera_fps`` each camera's own.
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    from procmem.bus import Bus, BusConfig
    from procmem.recording.replay import ReplayOptions, replay
    from procmem.wire import keys

    protocol, folder_name = ("tls", str(secure)) if secure else ("tcp", None)
    with contextlib.ExitStack() as stack:
        launcher, port = stack.enter_context(
            _launched(compose, folder, "deterministic", mode, secure, replicas, cameras)
        )
        endpoint = (f"{protocol}/127.0.0.1:{port}",)
        buses = {
            ns: stack.enter_context(
                Bus(BusConfig(connect=endpoint, namespace=ns, secure=folder_name), "replay")
            )
            for ns in namespaces(cameras)
        }
        pids = {name: st.pid for name, st in launcher.status().items() if st.pid}
        pids["replay"] = os.getpid()
        opts = ReplayOptions(
            rate=0.0, lockstep=True, window=window, keys=("frame", "demo/control"), ack_from=TERMINAL
        )
        pool = stack.enter_context(ThreadPoolExecutor(len(buses)))

        def measure(path: Path) -> dict[str, Any]:
            before = {name: cpu_s(pid) for name, pid in pids.items()}
            began = time.perf_counter()
            runs = [pool.submit(replay, bus, [path], opts) for bus in buses.values()]
            stats = dict(zip(buses, (run.result() for run in runs), strict=True))
            wall = time.perf_counter() - began if cameras > 1 else stats[next(iter(stats))].seconds
            frames = sum(st.frames for st in stats.values())
            cpu: dict[str, float] = {}
            for name, pid in pids.items():
                stage = keys.service_of(name.rpartition("/")[2])
                cpu[stage] = cpu.get(stage, 0.0) + 1e3 * (cpu_s(pid) - before[name]) / frames
            out = {"fps": frames / wall, "cpu_ms_per_frame": cpu}
            if cameras > 1:
                out["camera_fps"] = {ns: st.frames / st.seconds for ns, st in stats.items()}
            return out

        yield measure


Round = tuple[dict[int, dict[str, Any]], dict[str, float], dict[str, Any] | None]
"""One interleaved round: a pass per replica count, the in-process pass, the cameras' pass."""


def interleaved(
    compose: Path,
    paths: list[Path],
    folder: Path,
    window: int,
    mode: str,
    passes: int,
    replicas: list[int],
    cameras: int = 1,
) -> dict[str, list[Round]]:
    """Per recording, ``passes`` rounds of a pipeline pass per replica count, an in-process pass,
    and (``cameras`` > 1) a pass through every camera's pipeline at once.

    Alternating them means a burst of other work on the machine hits every side of a round alike;
    one warm-up round first (caches, publishers, models).
    """
    out = {}
    with contextlib.ExitStack() as stack:
        pipelines = {
            n: stack.enter_context(_pipeline(compose, folder, window, mode, replicas=n)) for n in replicas
        }
        several = (
            stack.enter_context(_pipeline(compose, folder, window, mode, cameras=cameras))
            if cameras > 1
            else None
        )

        def one_round(path: Path, baseline: InProcess) -> Round:
            by_replicas = {n: measure(path) for n, measure in pipelines.items()}
            return by_replicas, baseline.run(), several(path) if several else None

        for path in paths:
            baseline = InProcess(path)
            one_round(path, baseline)
            out[path.stem] = [one_round(path, baseline) for _ in range(passes)]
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


def live(
    compose: Path, path: Path, folder: Path, seconds: float, mode: str, cameras: int = 1
) -> dict[str, Any]:
    """A capture process per camera plays ``path`` as a 30 fps camera in a loop; latencies, losses,
    RSS over ``seconds`` from the moment every camera's first observation arrived. With ``cameras`` > 1 each camera's figures are under ``cameras`` and the top level
    holds them all together."""
    import subprocess
    import sys

    from procmem.bus import Bus, BusConfig, Inbox
    from procmem.launcher.cameras import camera_name
    from procmem.wire import codec, keys

    spaces = namespaces(cameras)
    obs_ms: dict[str, list[float]] = {ns: [] for ns in spaces}
    exe_ms: dict[str, list[float]] = {ns: [] for ns in spaces}
    seqs: dict[str, list[int]] = {ns: [] for ns in spaces}
    errors: dict[str, str] = {}
    with _launched(compose, folder, "live", mode, cameras=cameras) as (launcher, port):
        endpoint = f"tcp/127.0.0.1:{port}"
        inbox = Inbox()
        with Bus(BusConfig(connect=(endpoint,)), "bench") as bus, contextlib.ExitStack() as stack:
            bus.subscribe([k.key(ns) for ns in spaces for k in (keys.OBSERVATION, keys.EXECUTION)], inbox)
            captures = {
                ns: stack.enter_context(
                    subprocess.Popen(
                        [
                            *(sys.executable, "-m", "procmem", "run", "capture", "--source", f"mcap:{path}"),
                            *("--loop", "--qos", "live", "-e", endpoint, "--mode", mode, "--namespace", ns),
                        ],
                        stderr=subprocess.PIPE,
                        text=True,
                    )
                )
                for ns in spaces
            }
            _first_observations(inbox, spaces, [*captures.values()])
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                item = inbox.get(timeout=0.2)
                if item is None:
                    continue
                now = time.time_ns()
                msg = codec.decode(item[1], item[2])
                ns = item[0].split("/")[1]
                if item[0].endswith("/observation"):
                    obs_ms[ns].append((now - msg.stamp_ns) / 1e6)
                    seqs[ns].append(msg.seq)
                else:
                    exe_ms[ns].append((now - msg.last_stamp_ns) / 1e6)
            rss = {name: _rss_mb(st.pid) for name, st in launcher.status().items() if st.pid}
            for ns, capture in captures.items():
                rss[camera_name(ns, "capture") if cameras > 1 else "capture"] = _rss_mb(capture.pid)
                capture.terminate()
                errors[ns] = capture.communicate(timeout=10)[1]
    per_camera = {
        ns: _live_figures(seconds, obs_ms[ns], exe_ms[ns], seqs[ns], _capture_line(errors[ns]))
        for ns in spaces
    }
    if cameras == 1:
        return {**per_camera[spaces[0]], "rss_mb": rss}
    together = _live_figures(
        seconds,
        [v for ns in spaces for v in obs_ms[ns]],
        [v for ns in spaces for v in exe_ms[ns]],
        [],
        "; ".join(f"{ns}: {fig['capture']}" for ns, fig in per_camera.items()),
    )
    for name in ("frames_lost_in_pipeline", "seq_restarts"):
        together[name] = sum(fig[name] for fig in per_camera.values())
    return {**together, "cameras": per_camera, "rss_mb": rss}


def _first_observations(inbox: Any, spaces: list[str], captures: list[Any]) -> None:
    """Wait (warm-up, not measured) until every camera's pipeline has produced an observation:
    a loaded machine can take seconds to start a capture, and the run measures the flow."""
    waiting, deadline = set(spaces), time.monotonic() + LIVE_START_S
    while waiting:
        if time.monotonic() > deadline or any(c.poll() is not None for c in captures):
            raise TransportError(
                f"live run: no observation from {', '.join(sorted(waiting))} within {LIVE_START_S:g} s"
            )
        item = inbox.get(timeout=0.2)
        if item is not None and item[0].endswith("/observation"):
            waiting.discard(item[0].split("/")[1])


def _capture_line(stderr: str) -> str:
    """What capture said when it stopped (frames, drops), from its last log lines."""
    line = next((ln for ln in reversed(stderr.splitlines()) if "stopped after" in ln), "")
    return line.split("capture: ")[-1]


def _live_figures(
    seconds: float, obs_ms: list[float], exe_ms: list[float], seqs: list[int], capture: str
) -> dict[str, Any]:
    """One camera's live figures: latency percentiles, and frames lost (gaps in the observations'
    seqs; a seq going back is the recording starting again)."""
    restarts = [i for i in range(1, len(seqs)) if seqs[i] < seqs[i - 1]]
    lost = sum(b - a - 1 for a, b in zip(seqs, seqs[1:], strict=False) if b > a)
    return {
        "seconds": seconds,
        "observations": len(obs_ms),
        "executions": len(exe_ms),
        "observation_ms": {"p50": percentile(obs_ms, 0.5), "p99": percentile(obs_ms, 0.99)},
        "execution_ms": {"p50": percentile(exe_ms, 0.5), "p99": percentile(exe_ms, 0.99)},
        "frames_lost_in_pipeline": lost,
        "seq_restarts": len(restarts),
        "capture": capture,
    }


def _rss_mb(pid: int | None) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def summarise(rounds: list[Round]) -> dict[str, Any]:
    """The interleaved passes of one size: every pass's figures, and the medians the report uses
    (the breakdown and the overhead from the first replica count; frames/s and ratio for each;
    the cameras' aggregate frames/s, its ratio to one process, and each camera's frames/s)."""
    counts = list(rounds[0][0])
    pairs = [(p[counts[0]], b) for p, b, _ in rounds]
    pipe = [p for p, _ in pairs]
    base = [b for _, b in pairs]
    names = list(pipe[0]["cpu_ms_per_frame"])
    cpu = {n: [p["cpu_ms_per_frame"][n] for p in pipe] for n in names}
    algorithms = [b["segmentation_ms"] + b["recognition_ms"] for b in base]
    out = {
        "passes": len(pairs),
        "pipeline_fps": [p["fps"] for p in pipe],
        "in_process_fps": [b["fps"] for b in base],
        "ratio": [p["fps"] / b["fps"] for p, b in pairs],
        "cpu_ms_per_frame": {n: statistics.median(v) for n, v in cpu.items()},
        "cpu_ms_per_frame_passes": cpu,
        "in_process_cpu_ms": {
            stage: statistics.median(b[f"{stage}_ms"] for b in base)
            for stage in ("segmentation", "recognition")
        },
        "outside_ms": [
            sum(p["cpu_ms_per_frame"].values()) - alg for p, alg in zip(pipe, algorithms, strict=True)
        ],
        "replicas": {
            n: {
                "pipeline_fps": [p[n]["fps"] for p, _, _ in rounds],
                "ratio": [p[n]["fps"] / b["fps"] for p, b, _ in rounds],
                "cpu_ms_per_frame": {
                    name: statistics.median(p[n]["cpu_ms_per_frame"][name] for p, _, _ in rounds)
                    for name in rounds[0][0][n]["cpu_ms_per_frame"]
                },
            }
            for n in counts
        },
    }
    several = [(c, b) for _, b, c in rounds if c is not None]
    if several:
        cams = list(several[0][0]["camera_fps"])
        out["cameras"] = {
            "count": len(cams),
            "aggregate_fps": [c["fps"] for c, _ in several],
            "ratio": [c["fps"] / b["fps"] for c, b in several],
            "camera_fps": {ns: [c["camera_fps"][ns] for c, _ in several] for ns in cams},
            "cpu_ms_per_frame": {
                name: statistics.median(c["cpu_ms_per_frame"][name] for c, _ in several)
                for name in several[0][0]["cpu_ms_per_frame"]
            },
        }
    return out


def scaling(cpu_ms: dict[str, float], measured_fps: float, in_process_ms: float) -> dict[str, Any]:
    """The scaling model over the measured stage costs, and its prediction for this machine.

    ``predicted_ratio`` compares the predictions (1 and more replicas here) with what the same
    algorithms allow in one process on one core (``1000 / in_process_ms``): both come from CPU
    time, so unlike the measured ratio it does not move with the machine's load.
    """
    import os

    from procmem.core.scaling import predict, replicas_needed

    cores = os.cpu_count() or 1
    here = predict(cpu_ms, cores)
    table = [
        {"cores": c, "hosts": h, "replicas": n, "fps": pr.fps, "limit": pr.limit}
        for h in MODEL_HOSTS
        for n in MODEL_REPLICAS
        for c in MODEL_CORES
        for pr in [predict(cpu_ms, c, h, {SCALED: n})]
    ]
    return {
        "cores": cores,
        "predicted_fps": here.fps,
        "limit": here.limit,
        "measured_fps": measured_fps,
        "in_process_bound_fps": 1e3 / in_process_ms,
        "predicted_ratio": {
            n: predict(cpu_ms, cores, 1, {SCALED: n}).fps * in_process_ms / 1e3 for n in MODEL_REPLICAS
        },
        "replicas_worth_running": {
            f"{c}x{h}": replicas_needed(cpu_ms, SCALED, c, h) for h in MODEL_HOSTS for c in MODEL_CORES
        },
        "table": table,
    }


def per_camera(cpu_ms: dict[str, float], cameras: int) -> dict[str, int]:
    """The scaling model's view of K cameras: each pipeline service runs once per camera (K
    processes sharing the frames); the router is shared, and so is the bench's replayer."""
    from procmem.wire import keys

    return {stage: cameras for stage in cpu_ms if stage in keys.SERVICES}


def parse_replicas(text: str) -> list[int]:
    """``1,2`` -> [1, 2]: the segmentation replica counts to measure, or InputError."""
    counts = [part.strip() for part in text.split(",")]
    if not all(c.isdigit() and int(c) >= 1 for c in counts):
        raise InputError(f"--replicas {text!r}: use counts >= 1, comma-separated, e.g. 1,2")
    return list(dict.fromkeys(int(c) for c in counts))


def run(args: argparse.Namespace) -> int:
    import tempfile

    from procmem.core.scaling import predict

    if args.passes < 1:
        raise InputError(f"--passes {args.passes}: must be >= 1")
    sizes = [parse_size(text) for text in args.sizes.split(",")]
    replicas = parse_replicas(args.replicas)
    if args.cameras < 1:
        raise InputError(f"--cameras {args.cameras}: must be >= 1")
    results: dict[str, Any] = {"window": args.window, "mode": args.mode, "sizes": {}}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        paths = [render(folder, w, h, args.executions, args.compression) for w, h in sizes]
        pairs = interleaved(
            args.compose, paths, folder, args.window, args.mode, args.passes, replicas, args.cameras
        )
        secured = tls_cost(args.compose, paths, folder, args.window, args.mode) if args.secure else {}
        for (w, h), path in zip(sizes, paths, strict=True):
            fig = summarise(pairs[path.stem])
            fig["in_process_cpu_ms"]["decode"] = InProcess(path).decode_ms
            algorithms = fig["in_process_cpu_ms"]["segmentation"] + fig["in_process_cpu_ms"]["recognition"]
            fig["model"] = scaling(
                fig["cpu_ms_per_frame"], statistics.median(fig["pipeline_fps"]), algorithms
            )
            for n, rep in fig["replicas"].items():
                rep["predicted_fps"] = predict(
                    fig["cpu_ms_per_frame"], fig["model"]["cores"], 1, {SCALED: n}
                ).fps
            if "cameras" in fig:
                fig["cameras"]["predicted_fps"] = predict(
                    fig["cpu_ms_per_frame"],
                    fig["model"]["cores"],
                    1,
                    per_camera(fig["cpu_ms_per_frame"], args.cameras),
                ).fps
            if secured:
                fig["secure"] = secured[path.stem]
            results["sizes"][f"{w}x{h}"] = fig
        if args.live_s > 0:
            results["live"] = live(args.compose, paths[0], folder, args.live_s, args.mode, args.cameras)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        report(args, results)
    return 0


def report(args: argparse.Namespace, results: dict[str, Any]) -> None:
    sizes = results["sizes"]
    passes = next(iter(sizes.values()))["passes"]
    print(
        f"lockstep replay (W={args.window}, {args.mode}s), frame in -> voting has its observation, vs the same code "
        f"in one process; {passes} interleaved pairs of passes per size: median (min-max)"
    )
    print(f"{'size':<9} {'pipeline fps':>20} {'in-process fps':>20} {'ratio':>17}")
    for size, fig in sizes.items():
        print(
            f"{size:<9} {_spread(fig['pipeline_fps'], '.1f'):>20} {_spread(fig['in_process_fps'], '.1f'):>20} "
            f"{_spread(fig['ratio'], '.2f'):>17}"
        )
    _report_replicas(sizes)
    if args.cameras > 1:
        _report_cameras(sizes)
    if args.secure:
        _report_tls(sizes)
    print(
        "CPU ms per frame in the pipeline (user + system, all threads of each process; median of the passes)"
    )
    names = list(next(iter(sizes.values()))["cpu_ms_per_frame"])
    print(f"{'size':<9} " + " ".join(f"{n:>12}" for n in names) + f" {'total':>7}")
    for size, fig in sizes.items():
        cpu = fig["cpu_ms_per_frame"]
        print(f"{size:<9} " + " ".join(f"{cpu[n]:>12.2f}" for n in names) + f" {sum(cpu.values()):>7.2f}")
    print("in one process, CPU ms per frame: segmentation, recognition (and decoding a frame payload)")
    for size, fig in sizes.items():
        ip = fig["in_process_cpu_ms"]
        print(
            f"{size:<9} segmentation {ip['segmentation']:.2f}  recognition {ip['recognition']:.2f}"
            f"  decode {ip['decode']:.2f}"
        )
    print("overhead: the pipeline's CPU per frame outside segmentation + recognition (in one process)")
    for size, fig in sizes.items():
        cpu, ip = fig["cpu_ms_per_frame"], fig["in_process_cpu_ms"]
        around = {stage: cpu[stage] - ip[stage] for stage in ("segmentation", "recognition") if stage in cpu}
        parts = [f"{n} {v:.2f}" for n, v in cpu.items() if n not in around]
        parts += [f"{n} service +{v:.2f}" for n, v in around.items()]
        print(f"{size:<9} {_spread(fig['outside_ms'], '.2f')} ms = " + ", ".join(parts))
    for size, fig in sizes.items():
        _report_model(size, fig["model"])
    if "live" in results:
        _report_live(results["live"])


def _report_replicas(sizes: dict[str, Any]) -> None:
    print(
        f"with N {SCALED} replicas (one pipeline each, passes interleaved): frames/s, ratio to one process, "
        "and the scaling model's prediction from the first pipeline's CPU costs"
    )
    print(
        f"{'size':<9} {'N':>2} {'pipeline fps':>20} {'ratio':>17} {'predicted':>10} {'measured/predicted':>19}"
    )
    for size, fig in sizes.items():
        for n, rep in fig["replicas"].items():
            measured = statistics.median(rep["pipeline_fps"])
            print(
                f"{size:<9} {n:>2} {_spread(rep['pipeline_fps'], '.1f'):>20} {_spread(rep['ratio'], '.2f'):>17} "
                f"{rep['predicted_fps']:>10.0f} {measured / rep['predicted_fps']:>19.2f}"
            )


def _report_cameras(sizes: dict[str, Any]) -> None:
    cams = next(iter(sizes.values()))["cameras"]
    spaces = list(cams["camera_fps"])
    print(
        f"{cams['count']} cameras through one router (one pipeline each, the file replayed into every "
        "camera at once, passes interleaved): aggregate frames/s, its ratio to one process, the scaling "
        "model's prediction, and each camera's frames/s"
    )
    print(
        f"{'size':<9} {'aggregate fps':>20} {'ratio':>17} {'predicted':>10} "
        + " ".join(f"{ns:>20}" for ns in spaces)
    )
    for size, fig in sizes.items():
        cams = fig["cameras"]
        print(
            f"{size:<9} {_spread(cams['aggregate_fps'], '.1f'):>20} {_spread(cams['ratio'], '.2f'):>17} "
            f"{cams['predicted_fps']:>10.0f} "
            + " ".join(f"{_spread(cams['camera_fps'][ns], '.1f'):>20}" for ns in spaces)
        )


def _report_tls(sizes: dict[str, Any]) -> None:
    print(
        f"a plain and a secured (mTLS + ACL) pipeline side by side, {TLS_PAIRS} alternating pairs of "
        "passes: median (min-max)"
    )
    print(f"{'size':<9} {'secured/plain fps':>22} {'secured fps':>12} {'plain fps':>10} {'CPU ms/frame':>15}")
    for size, fig in sizes.items():
        tls = fig["secure"]
        print(
            f"{size:<9} {_spread(tls['ratio'], '.2f'):>22} {statistics.median(tls['secure_fps']):>12.1f} "
            f"{statistics.median(tls['plain_fps']):>10.1f} "
            f"{statistics.median(tls['secure_cpu_ms']):>7.2f} / {statistics.median(tls['plain_cpu_ms']):.2f}"
        )


def _report_model(size: str, model: dict[str, Any]) -> None:
    print(
        f"scaling model at {size} (from the CPU costs above; each process at most one core): "
        f"predicted frames/s (limit) for C cores per host, H hosts, N {SCALED} replicas"
    )
    print(f"{'H':>2} {'N':>2} " + " ".join(f"{f'C={c}':>22}" for c in MODEL_CORES))
    for h in MODEL_HOSTS:
        for n in MODEL_REPLICAS:
            row = [r for r in model["table"] if r["hosts"] == h and r["replicas"] == n]
            cells = " ".join(f"{_cell(r):>22}" for r in row)
            print(f"{h:>2} {n:>2} {cells}")
    worth = ", ".join(f"{k} {v}" for k, v in model["replicas_worth_running"].items())
    print(f"  {SCALED} replicas worth running (cores x hosts: N): {worth}")
    print(
        f"  this machine ({model['cores']} cores, 1 host, 1 {SCALED}): predicted {model['predicted_fps']:.0f} "
        f"({model['limit']}), measured {model['measured_fps']:.1f} "
        f"({model['measured_fps'] / model['predicted_fps']:.2f} of the prediction)"
    )
    ratios = ", ".join(f"N={n} {r:.2f}" for n, r in model["predicted_ratio"].items())
    print(
        f"  predicted ratio to one process on one core ({model['in_process_bound_fps']:.0f} frames/s "
        f"from its CPU time) here: {ratios}"
    )


def _cell(prediction: dict[str, Any]) -> str:
    return f"{prediction['fps']:.0f} ({prediction['limit']})"


def _report_live(lv: dict[str, Any]) -> None:
    cameras = lv.get("cameras", {})
    print(
        f"live 320x240 at 30 fps for {lv['seconds']:g} s"
        + (f", {len(cameras)} cameras (all together, then each)" if cameras else "")
        + f": {lv['observations']} observations, {lv['executions']} executions, "
        f"{lv['frames_lost_in_pipeline']} frames lost in the pipeline"
    )
    for name, fig in [("", lv), *cameras.items()]:
        if name:
            print(
                f" {name}: {fig['observations']} observations, {fig['executions']} executions, "
                f"{fig['frames_lost_in_pipeline']} frames lost in the pipeline"
            )
        obs, exe = fig["observation_ms"], fig["execution_ms"]
        print(f"  capture -> observation  p50 {obs['p50']:.1f} ms  p99 {obs['p99']:.1f} ms")
        print(f"  last frame -> execution p50 {exe['p50']:.1f} ms  p99 {exe['p99']:.1f} ms")
        if name or not cameras:
            print(f"  capture: {fig['capture']}")
    print("  resident memory (MB): " + ", ".join(f"{k} {v:.0f}" for k, v in lv["rss_mb"].items()))
