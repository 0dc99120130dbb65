"""The main job: learn the paper's four tasks from demonstrations, then recognise them from cues.

``run_demo`` starts the router and the five services from compose.yaml as local processes,
replays the bundled training demonstrations in lockstep (the memory learns one procedure per
task, consolidating the three demonstrations of each), then replays the cue recordings (the first
1, 2, 3 executions of each task) and collects the TaskRecognition published after each cue's
last execution: the activation of every procedure, as the paper's Figs 9-12 plot it.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from procmem import settings
from procmem.bus import Bus, BusConfig, Inbox
from procmem.errors import ConfigError
from procmem.recording.replay import ReplayOptions, replay
from procmem.wire import codec, keys
from procmem.wire.messages import MemoryStats, ProcedureLearned, TaskRecognition
from procmem.workflows.report import Activations

log = logging.getLogger(__name__)

MEMORY_QUERY_S = 5.0
CUE = re.compile(r"^(?P<task>.+)-cue(?P<k>\d+)\.mcap$")


@dataclass(frozen=True, slots=True)
class DemoOptions:
    """Where the demo's inputs are and where its outputs go."""

    compose: Path | None = None
    """None: ./compose.yaml, or the one installed with the package (``bundle.compose_file``)."""
    recordings: Path | None = None
    """None: ./recordings, the checkout's, or rendered into ``out`` (``bundle.recordings_folder``)."""
    out: Path = Path("procmem-demo")
    port: int = 7447
    namespace: str = keys.DEFAULT_NAMESPACE
    window: int = 8
    connect: tuple[str, ...] = ()
    """A running pipeline to use (containers, several hosts); empty: launch compose.yaml's locally."""
    secure: Path | None = None
    """A ``procmem certs`` folder: a secured bus (made there first when the demo launches the pipeline)."""


@dataclass
class DemoResult:
    """What the memory learned and how it recognised each cue."""

    learned: dict[str, ProcedureLearned] = field(default_factory=dict)
    recognitions: dict[tuple[str, int], TaskRecognition] = field(default_factory=dict)
    cues: list[tuple[str, int]] = field(default_factory=list)
    """Every cue replayed (a cue that produced no execution has no recognition)."""

    def activations(self) -> Activations:
        acts: Activations = {}
        for (task, k), rec in sorted(self.recognitions.items()):
            acts.setdefault(task, {})[k] = {c.name: c.activation for c in rec.candidates}
        return acts

    def recognised(self) -> dict[tuple[str, int], str]:
        return {key: rec.name or "-" for key, rec in self.recognitions.items()}

    @property
    def correct(self) -> int:
        return sum(rec.name == task for (task, _), rec in self.recognitions.items())

    def to_json(self) -> str:
        """Every learned procedure and recognition in full: the same recordings give the same text."""
        data = {
            "learned": {name: dataclasses.asdict(msg) for name, msg in sorted(self.learned.items())},
            "recognitions": [
                {"task": task, "k": k, **dataclasses.asdict(rec)}
                for (task, k), rec in sorted(self.recognitions.items())
            ],
        }
        return json.dumps(data, indent=1, sort_keys=True) + "\n"


def find_recordings(folder: Path) -> tuple[list[Path], list[tuple[str, int, Path]]]:
    """The training demonstrations and the cue recordings (task, k, path), in a fixed order."""
    train = sorted((folder / "train").glob("*.mcap"))
    cues = sorted(
        (m["task"], int(m["k"]), p)
        for p in (folder / "cue").glob("*.mcap")
        if (m := CUE.match(p.name)) is not None
    )
    if not train or not cues:
        raise ConfigError(
            "--recordings",
            str(folder),
            "needs train/*.mcap and cue/<task>-cue<k>.mcap (leave --recordings out to use or render the bundled ones)",
        )
    return train, cues


def pipeline_env(
    port: int, db: Path, *, qos: str = "deterministic", namespace: str = keys.DEFAULT_NAMESPACE
) -> dict[str, str]:
    """Environment for compose.yaml when a program replays into the pipeline itself.

    The router on ``port``, the memory in ``db``, no camera (replay plays its part), quiet logs.
    """
    return {
        **settings.environment(),
        "PROCMEM_PORT": str(port),
        "PROCMEM_NAMESPACE": namespace,
        "PROCMEM_DB": str(db.resolve()),
        "PROCMEM_SOURCE": "none",
        "PROCMEM_QOS": qos,
        "PROCMEM_LOG": "warning",
    }


def run_demo(opts: DemoOptions, progress: Callable[[str], None]) -> DemoResult:
    """Launch (unless ``opts.connect`` names a running pipeline), learn, recognise, stop.

    ``progress`` receives one line per step.
    """
    from procmem.launcher import Launcher
    from procmem.workflows.bundle import compose_file, recordings_folder

    opts.out.mkdir(parents=True, exist_ok=True)
    train, cues = find_recordings(recordings_folder(opts.recordings, opts.out, progress))
    compose = compose_file(opts.compose)
    secure = str(opts.secure) if opts.secure else None
    if opts.connect:
        progress(f"using the pipeline at {', '.join(opts.connect)} (namespace {opts.namespace})")
        cfg = BusConfig(connect=opts.connect, namespace=opts.namespace, secure=secure)
        if secure:
            settings.check_secure_endpoints(cfg)
        return teach_and_recognise(cfg, train, cues, opts.window, progress)
    for stale in opts.out.glob("memory.sqlite3*"):
        stale.unlink()
    env = pipeline_env(opts.port, opts.out / "memory.sqlite3", namespace=opts.namespace)
    if opts.secure:
        from procmem.secure.config import write_deployment

        for line in write_deployment(opts.secure):
            progress(f"certs: {line}")
    env = settings.launch_environment(env, secure=secure)
    protocol = "tls" if secure else "tcp"
    progress(f"starting the router and the five services from {compose} (logs: {opts.out / 'services.log'})")
    with (
        open(opts.out / "services.log", "w") as service_log,
        Launcher(compose, env=env, output=service_log, timeout_s=120),
    ):
        cfg = BusConfig(
            connect=(f"{protocol}/127.0.0.1:{opts.port}",), namespace=opts.namespace, secure=secure
        )
        return teach_and_recognise(cfg, train, cues, opts.window, progress)


def teach_and_recognise(
    cfg: BusConfig,
    train: list[Path],
    cues: list[tuple[str, int, Path]],
    window: int,
    progress: Callable[[str], None],
) -> DemoResult:
    """Replay the demonstrations, then the cues, in lockstep into the pipeline at ``cfg``.

    Two sessions, as on a secured bus two identities: the replay plays the camera, the demo listens
    as an app.
    """
    result = DemoResult(cues=[(task, k) for task, k, _ in cues])
    with Bus(cfg, "demo") as bus, Bus(cfg, "replay") as camera:
        inbox = Inbox()
        bus.subscribe(
            [keys.TASK_RECOGNIZED.key(cfg.namespace), keys.PROCEDURE_LEARNED.key(cfg.namespace)], inbox
        )
        known = _procedures_known(bus)
        if known:
            progress(f"note: the memory already holds {known} procedures; they take part in recognition")
        replay_opts = ReplayOptions(rate=0.0, lockstep=True, window=window, keys=("frame", "demo/control"))
        for i, path in enumerate(train, 1):
            replay(camera, [path], replay_opts)
            for msg in _collect(inbox, lambda m: isinstance(m, ProcedureLearned)):
                if isinstance(msg, ProcedureLearned):
                    result.learned[msg.name] = msg
                    steps = " -> ".join(f"{a} {o}" for o, a in msg.sequence)
                    progress(
                        f"learn     [{i:2}/{len(train)}] {path.name:<22} {msg.name}: {steps} "
                        f"({msg.demonstrations} demonstration{'s' if msg.demonstrations > 1 else ''})"
                    )
        for i, (task, k, path) in enumerate(cues, 1):
            replay(camera, [path], replay_opts)
            got = _collect(inbox, functools.partial(_cue_of_length, k=k))
            recs = [m for m in got if isinstance(m, TaskRecognition)]
            if not recs:
                progress(f"recognise [{i:2}/{len(cues)}] {path.name:<22} no execution recognised")
                continue
            rec = result.recognitions[(task, k)] = recs[-1]
            best = rec.candidates[0] if rec.candidates else None
            score = f"T={best.activation:.4f} m={best.match:.3f}" if best else "no candidate"
            progress(
                f"recognise [{i:2}/{len(cues)}] {path.name:<22} cue of {len(rec.cue)} -> {rec.name} ({score})"
            )
    return result


def _procedures_known(bus: Bus) -> int:
    """How many procedures the memory holds before the demo (0 if it does not answer)."""
    for stats in bus.query(keys.memory_key(bus.cfg.namespace, "stats"), timeout_s=MEMORY_QUERY_S):
        if isinstance(stats, MemoryStats):
            return stats.procedures
    return 0


def _cue_of_length(msg: Any, k: int) -> bool:
    return isinstance(msg, TaskRecognition) and len(msg.cue) >= k


def _collect(inbox: Inbox, last: Callable[[Any], bool], timeout_s: float = 2.0) -> list[Any]:
    """The messages in ``inbox`` up to the one for which ``last`` holds (or all, after the timeout).

    Lockstep replay returns once the memory acknowledged everything, but the memory's outputs
    travel on other keys than its acknowledgement, so the final one may still be a moment away.
    """
    out: list[Any] = []
    deadline = time.monotonic() + timeout_s
    while (remaining := deadline - time.monotonic()) > 0:
        item = inbox.get(timeout=min(remaining, 0.5))
        if item is None:
            continue
        out.append(codec.decode(item[1], item[2]))
        if last(out[-1]):
            while (extra := inbox.get(timeout=0.0)) is not None:
                out.append(codec.decode(extra[1], extra[2]))
            break
    return out
