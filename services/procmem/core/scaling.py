"""The pipeline's scaling model: frames/s from each stage's CPU cost, for C cores on H hosts.

Each stage is one process (a replicated stage is N processes sharing its frames) and a process
uses at most one core: its loop holds the GIL. So a stage with cost ``c`` ms per frame and ``n``
replicas allows at most ``1000 n / c`` frames/s, and a host's cores allow ``1000 C / load``
where ``load`` is the CPU per frame of the processes placed on it. The processes are placed on
the hosts largest first, each on the least loaded host (longest processing time first). The
prediction is the smallest of these bounds, and the limit is what sets it. It is an upper bound:
waiting (lockstep acks, scheduling several processes on a core, other jobs) comes on top.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

MS_PER_S = 1000.0


@dataclass(frozen=True, slots=True)
class Process:
    """One process of a stage: its replica's share of the stage's CPU per frame."""

    stage: str
    replica: int
    cpu_ms: float


@dataclass(frozen=True, slots=True)
class Prediction:
    """Predicted frames/s, what limits it, and where each process runs."""

    fps: float
    limit: str
    """A stage's name (its processes are each a core's worth busy) or ``cores`` (every core busy)."""
    hosts: tuple[tuple[Process, ...], ...]

    def host_load_ms(self) -> list[float]:
        return [sum(p.cpu_ms for p in host) for host in self.hosts]


def processes(cpu_ms: Mapping[str, float], replicas: Mapping[str, int]) -> list[Process]:
    """Every process: a stage with N replicas is N processes of 1/N its cost each."""
    out: list[Process] = []
    for stage, cost in cpu_ms.items():
        n = replicas.get(stage, 1)
        if n < 1:
            raise ValueError(f"{stage}: replicas must be >= 1, got {n}")
        if cost < 0:
            raise ValueError(f"{stage}: CPU per frame must be >= 0, got {cost}")
        out.extend(Process(stage, i, cost / n) for i in range(n))
    return out


def place(procs: list[Process], hosts: int) -> tuple[tuple[Process, ...], ...]:
    """Largest process first, each onto the least loaded host (ties: the lowest host number)."""
    if hosts < 1:
        raise ValueError(f"hosts must be >= 1, got {hosts}")
    placed: list[list[Process]] = [[] for _ in range(hosts)]
    loads = [0.0] * hosts
    for proc in sorted(procs, key=lambda p: (-p.cpu_ms, p.stage, p.replica)):
        host = min(range(hosts), key=lambda h: (loads[h], h))
        placed[host].append(proc)
        loads[host] += proc.cpu_ms
    return tuple(tuple(host) for host in placed)


def predict(
    cpu_ms: Mapping[str, float], cores: int, hosts: int = 1, replicas: Mapping[str, int] | None = None
) -> Prediction:
    """Frames/s the stages' CPU costs allow on ``hosts`` hosts of ``cores`` cores each."""
    if cores < 1:
        raise ValueError(f"cores must be >= 1, got {cores}")
    procs = processes(cpu_ms, replicas or {})
    placement = place(procs, hosts)
    bounds: list[tuple[float, str]] = []
    busiest = max(procs, key=lambda p: p.cpu_ms, default=None)
    if busiest is not None and busiest.cpu_ms > 0:
        bounds.append((MS_PER_S / busiest.cpu_ms, busiest.stage))
    busiest_host = max(sum(p.cpu_ms for p in host) for host in placement)
    if busiest_host > 0:
        bounds.append((MS_PER_S * cores / busiest_host, "cores"))
    fps, limit = min(bounds, key=lambda b: b[0], default=(float("inf"), "nothing"))
    return Prediction(fps=fps, limit=limit, hosts=placement)


def replicas_needed(cpu_ms: Mapping[str, float], stage: str, cores: int, hosts: int = 1) -> int:
    """The fewest replicas of ``stage`` past which more replicas predict no more frames/s."""
    best = predict(cpu_ms, cores, hosts)
    n = 1
    while True:
        more = predict(cpu_ms, cores, hosts, {stage: n + 1})
        if more.fps <= best.fps * (1 + 1e-9):
            return n
        best, n = more, n + 1
