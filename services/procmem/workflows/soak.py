"""A soak: the pipeline's processes run for minutes, a looping lockstep source feeds them, and a
seeded chaos schedule SIGKILLs services and the router; then what the memory learned is compared
with what the same recordings teach the same services in one process.

Every kill must be survived without loss: the launcher restarts the process, lockstep plays the
interrupted recording again (``recording.lockstep``), and the procedures come out as in a clean run.
"""

from __future__ import annotations

import collections
import io
import random
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from procmem.bus import Bus, BusConfig, wait_for
from procmem.errors import ProcmemError
from procmem.recording.replay import ReplayOptions, ReplayStats, replay
from procmem.wire import keys, messages, streams

VICTIMS = ("segmentation", "recognition", "voting", "memory", "router")
"""What the chaos schedule kills (capture takes no part in a replay)."""
SOURCE_KEYS = ("frame", "demo/control")


@dataclass
class SoakReport:
    """What a soak did and found."""

    minutes: float
    seed: int
    frames_in: int = 0
    """Frames the looping source published (every attempt)."""
    frames_out: int = 0
    """Distinct frames recognition observed (Observations, repeats after a rewind counted once)."""
    passes: int = 0
    rewinds: int = 0
    kills: list[tuple[float, str]] = field(default_factory=list)
    """(seconds into the soak, process) of every SIGKILL."""
    restarts: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, dict[str, int]] = field(default_factory=dict)
    """Per service, its last ack's drops by reason."""
    error: str | None = None
    learned: dict[str, list[list[str]]] = field(default_factory=dict)
    clean: dict[str, list[list[str]]] = field(default_factory=dict)
    demonstrations: dict[str, int] = field(default_factory=dict)

    @property
    def equal(self) -> bool:
        return self.learned == self.clean

    def lines(self) -> list[str]:
        drops = ", ".join(f"{s} {d}" for s, d in self.dropped.items() if d) or "none"
        kills = collections.Counter(v for _, v in self.kills)
        return [
            f"soak: {self.minutes:g} min, chaos seed {self.seed}",
            f"frames in {self.frames_in}, frames out {self.frames_out} (distinct), passes {self.passes}, "
            f"rewinds {self.rewinds}",
            "kills: " + (", ".join(f"{v} {n}" for v, n in sorted(kills.items())) or "none"),
            "restarts: " + ", ".join(f"{s} {n}" for s, n in self.restarts.items()),
            f"drops by reason: {drops}",
            "demonstrations learned: "
            + ", ".join(f"{n} {c}" for n, c in sorted(self.demonstrations.items())),
            f"procedures equal a clean run's: {'yes' if self.equal else 'NO'}"
            + (f"; replay failed: {self.error}" if self.error else ""),
        ]


def clean_procedures(files: list[Path]) -> dict[str, list[list[str]]]:
    """What the memory learns from ``files`` when the same services run in one process."""
    from procmem.persistence.models import load_model
    from procmem.persistence.store import MemoryStore
    from procmem.recording.reader import open_recording
    from procmem.services.memory import MemoryService
    from procmem.services.pipeline import InProcessPipeline
    from procmem.services.recognition import RecognitionService
    from procmem.services.segmentation import SegmentationService
    from procmem.services.voting import VotingService
    from procmem.wire import codec

    learned: dict[str, list[list[str]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        memory = MemoryService(MemoryStore(Path(tmp) / "clean.sqlite3"))
        pipe = InProcessPipeline(
            [SegmentationService(), RecognitionService(load_model()), VotingService(), memory]
        )
        for path in files:
            for m in open_recording(path).messages():
                suffix = m.key.split("/", 2)[2]
                if suffix in SOURCE_KEYS:
                    for out in pipe.feed(suffix, codec.decode(m.payload, m.encoding)):
                        if isinstance(out.msg, messages.ProcedureLearned):
                            learned[out.msg.name] = out.msg.sequence
        pipe.close()
    return learned


def soak(
    files: list[Path],
    minutes: float,
    seed: int,
    *,
    compose: Path,
    env: dict[str, str],
    port: int,
    window: int = 8,
    mean_gap_s: float = 30.0,
    progress: Callable[[str], None] = lambda line: None,
) -> SoakReport:
    """Run the pipeline from ``compose`` for ``minutes`` under a seeded chaos schedule."""
    from procmem.launcher import Launcher

    report = SoakReport(minutes, seed)
    cfg = BusConfig(connect=(f"tcp/127.0.0.1:{port}",))
    rng = random.Random(seed)
    stop = threading.Event()
    seen: set[tuple[str, int]] = set()
    stats: list[ReplayStats] = []
    began = time.monotonic()

    def on_observation(_key: str, _payload: bytes, _encoding: str, tag: streams.Tag | None) -> None:
        if tag is not None and tag.seq is not None:
            seen.add((tag.stream, tag.seq))

    def play() -> None:
        opts = ReplayOptions(rate=0.0, lockstep=True, window=window, loop=True, keys=SOURCE_KEYS)
        try:
            with Bus(cfg, "soak-replay") as player:
                stats.append(replay(player, files, opts, stop))
        except ProcmemError as exc:
            report.error = str(exc)
        finally:
            stop.set()

    log = io.StringIO()
    with Launcher(compose, env=env, output=log, timeout_s=120) as up, Bus(cfg, "soak") as bus:
        bus.listen_tagged(bus.key(keys.OBSERVATION.suffix), on_observation)
        player = threading.Thread(target=play, name="soak-replay", daemon=True)
        player.start()
        deadline = began + minutes * 60
        while not stop.wait(min(rng.expovariate(1 / mean_gap_s), max(0.0, deadline - time.monotonic()))):
            if time.monotonic() >= deadline:
                break
            victim = rng.choice(VICTIMS)
            report.kills.append((round(time.monotonic() - began, 1), victim))
            progress(f"{report.kills[-1][0]:8.1f} s: SIGKILL {victim}")
            up.procs[victim].kill()
        stop.set()
        player.join(600)
        healthy = [name for name in up.names if up.project.services[name].healthcheck is not None]
        wait_for(lambda: all(up.healthy(name) for name in healthy), 120)  # the last kill, mended
        report.restarts = {name: s.restarts for name, s in up.status().items()}
        for ack in bus.query(keys.ack_key(bus.cfg.namespace, "*")):
            if isinstance(ack, messages.Ack):
                report.dropped[ack.service] = ack.dropped
        found = bus.query(keys.memory_key(bus.cfg.namespace, "procedures"))
    listed = next((m for m in found if isinstance(m, messages.ProcedureList)), None)
    if listed is not None:
        report.learned = {p.name: p.sequence for p in listed.procedures}
        report.demonstrations = {p.name: p.demonstrations for p in listed.procedures}
    if stats:
        report.frames_in, report.passes, report.rewinds = stats[0].frames, stats[0].passes, stats[0].rewinds
    report.frames_out = len(seen)
    report.clean = clean_procedures(files)
    return report
