"""``procmem run memory``: the EM-ART procedural memory service (learn demonstrations, recognise tasks).

Examples::

    procmem run memory --db memory.sqlite3
    procmem run memory --db memory.sqlite3 --recall ordered --namespace lab

Inputs: ``execution/**`` (Executions and the DemoControl marks voting forwards, in order) and
``ack/voting``. Between ``start`` and ``end`` the executions are collected and learned as one
procedure named by the mark (same-name demonstrations are consolidated by sequence voting); outside
a demonstration each execution extends the recognition cue (``reset`` clears it) and a
TaskRecognition is published. A queryable on ``memory/**`` answers ``procedures``,
``procedure/<id>``, ``recall?cue=obj:action,...[;mode=ordered]`` and ``stats``.

The memory library itself (``ProceduralMemory``, ``FusionART``) is ``procmem.memory``; the bus and
the store are opened inside ``main``.
"""

from __future__ import annotations

import argparse
import logging
import threading
from typing import TYPE_CHECKING, Any

from procmem.core.emart import Mode, ProceduralMemory, RecallCandidate
from procmem.services.service import Output, Service
from procmem.wire import keys, messages

if TYPE_CHECKING:
    from procmem.persistence.store import MemoryStore

log = logging.getLogger(__name__)

DEMO_LIMIT = 64
"""Executions kept per demonstration; a demonstration that never ends is cut here."""
CUE_LIMIT = 64
"""Executions kept in the recognition cue (the oldest are dropped)."""
TOP = 5
"""Candidates published per recognition."""

Pair = tuple[str, str]


class MemoryService(Service):
    """Learns demonstrations into a ProceduralMemory persisted in a MemoryStore; recognises cues."""

    name = "memory"
    inputs = (keys.EXECUTION_STREAM, "ack/voting")
    outputs = (keys.TASK_RECOGNIZED, keys.PROCEDURE_LEARNED)
    queryable = "memory/**"

    def __init__(
        self, store: MemoryStore, *, mode: Mode = "seed", demo_limit: int = DEMO_LIMIT, top: int = TOP
    ) -> None:
        from procmem.persistence.store import replay

        self.store, self.mode, self.demo_limit, self.top = store, mode, demo_limit, top
        self.memory = ProceduralMemory(mode=mode)
        self.demos = replay(store, self.memory)
        self.lock = threading.Lock()
        self.demo: list[Pair] | None = None
        self.demo_name = ""
        self.cut = False
        self.cue: list[Pair] = []
        self.processed = 0
        self.pending: list[messages.Ack] = []
        self.learned = self.recognitions = self.ignored = 0
        log.info(
            "memory: %d procedures from %d demonstrations in %s",
            self.memory.n_procedures,
            sum(map(len, self.demos.values())),
            store.path,
        )

    # -- messages -------------------------------------------------------------------------------

    def handle(self, key: str, msg: Any) -> list[Output]:
        with self.lock:
            if key.startswith("execution"):
                self.processed += 1
                if isinstance(msg, messages.Execution):
                    return self._execution(msg)
                if isinstance(msg, messages.DemoControl):
                    return self._control(msg)
            elif isinstance(msg, messages.Ack):
                self.pending.append(msg)
                return []
            self.ignored += 1
            log.warning("memory: ignored a %s on %s", type(msg).__name__, key)
            return []

    def ack(self, key: str, msg: Any) -> messages.Ack | None:
        """Voting's watermark, once every message it had emitted by then was processed here."""
        with self.lock:
            done = None
            while self.pending and self.processed >= (self.pending[0].emitted or 0):
                done = self.pending.pop(0)
            if done is None:
                return None
            return self.make_ack(frame_seq=done.frame_seq, controls=done.controls)

    def _execution(self, e: messages.Execution) -> list[Output]:
        pair = (e.object, e.action)
        if self.demo is not None:
            if len(self.demo) < self.demo_limit:
                self.demo.append(pair)
                if len(self.demo) == self.demo_limit:
                    log.warning(
                        "memory: demonstration %r reached %d executions without an end; learning it now",
                        self.demo_name,
                        self.demo_limit,
                    )
                    self.cut = True
                    return self._learn(e.stamp_ns)
            return []
        if self.cut:  # executions of a cut demonstration, until its end mark
            return []
        self.cue = [*self.cue, pair][-CUE_LIMIT:]
        rec = self.recognition(self.cue, seq=self.recognitions, stamp_ns=e.stamp_ns, mode=self.mode)
        self.recognitions += 1
        return [(keys.TASK_RECOGNIZED, rec)]

    def _control(self, c: messages.DemoControl) -> list[Output]:
        if c.command == "end":
            if self.demo is None:
                if not self.cut:
                    log.warning("memory: end of %r without a start; ignored", c.task)
                self.cut = False
                return []
            return self._learn(c.stamp_ns)
        if self.demo:
            log.warning("memory: demonstration %r never ended; discarded", self.demo_name)
        self.demo, self.cut = None, False
        if c.command == "start":
            self.demo, self.demo_name = [], c.task
        else:
            self.cue = []
        return []

    def _learn(self, stamp_ns: int) -> list[Output]:
        from procmem.persistence.store import Demonstration, procedure_row

        demo, name = self.demo or [], self.demo_name
        self.demo = None
        if not demo:
            log.warning("memory: empty demonstration of %r ignored", name)
            return []
        before = self.memory.n_procedures
        seqs = [*self.demos.get(name, []), demo]
        j = self.memory.consolidate(seqs, name)
        row = procedure_row(self.memory, j)
        self.store.record(Demonstration(name, demo, stamp_ns), [row])
        self.demos[name] = seqs
        self.learned += 1
        learned = messages.ProcedureLearned(
            seq=self.learned - 1,
            stamp_ns=stamp_ns,
            procedure_id=j,
            name=row.name,
            sequence=[list(p) for p in row.sequence],
            demonstrations=max(row.demonstrations, 1),
            created=self.memory.n_procedures > before,
        )
        return [(keys.PROCEDURE_LEARNED, learned)]

    # -- answers --------------------------------------------------------------------------------

    def recognition(
        self, cue: list[Pair], *, seq: int, stamp_ns: int, mode: Mode
    ) -> messages.TaskRecognition:
        """Rank the procedures against ``cue``; the best one's full and remaining sequences."""
        found: list[RecallCandidate] = self.memory.recognize(cue, mode=mode, top=self.top)
        best = found[0] if found else None
        return messages.TaskRecognition(
            seq=seq,
            stamp_ns=stamp_ns,
            mode=mode,
            cue=[list(p) for p in cue],
            candidates=[
                messages.Candidate(
                    procedure_id=c.procedure_id, name=c.name, activation=c.activation, match=c.match
                )
                for c in found
            ],
            procedure_id=best.procedure_id if best else None,
            name=best.name if best else None,
            sequence=[list(p) for p in self.memory.recall(best.procedure_id)] if best else [],
            remaining=[list(p) for p in best.remaining] if best else [],
        )

    def procedure(self, j: int) -> messages.Procedure:
        return messages.Procedure(
            procedure_id=j,
            name=self.memory.names_[j],
            sequence=[list(p) for p in self.memory.recall(j)],
            demonstrations=self.memory.demonstrations_[j],
        )

    def query(self, path: str, params: str) -> Any:
        """The answer to ``memory/<path>?<params>``: a message, or ReplyError."""
        with self.lock:
            args = dict(p.partition("=")[::2] for p in params.replace("&", ";").split(";") if p)
            if path == "procedures":
                return messages.ProcedureList(
                    procedures=[self.procedure(j) for j in range(self.memory.n_procedures)]
                )
            if path.startswith("procedure/"):
                ident = path.removeprefix("procedure/")
                if not ident.isdigit() or int(ident) >= self.memory.n_procedures:
                    return messages.ReplyError(error=f"no procedure {ident!r}")
                return self.procedure(int(ident))
            if path == "recall":
                return self._recall_query(args)
            if path == "stats":
                return messages.MemoryStats(
                    procedures=self.memory.n_procedures,
                    executions=self.memory.n_executions,
                    objects=list(self.memory.objects_),
                    actions=list(self.memory.actions_),
                    learned=self.learned,
                    recognitions=self.recognitions,
                )
            return messages.ReplyError(
                error=f"unknown memory query {path!r}: use procedures, procedure/<id>, recall?cue=..., stats"
            )

    def _recall_query(self, args: dict[str, str]) -> Any:
        if "cue" not in args:
            return messages.ReplyError(error="recall needs cue=object:action,object:action,...")
        mode = args.get("mode", self.mode)
        if mode not in ("seed", "ordered"):
            return messages.ReplyError(error=f"mode must be seed or ordered, not {mode!r}")
        cue: list[Pair] = []
        for item in filter(None, args["cue"].split(",")):
            obj, sep, act = item.rpartition(":")
            if not sep or not obj or not act:
                return messages.ReplyError(error=f"cue item {item!r} is not object:action")
            cue.append((obj, act))
        return self.recognition(cue, seq=0, stamp_ns=0, mode=mode)  # type: ignore[arg-type]

    def answer(self, key: str, parameters: str) -> tuple[str, Any]:
        """Gets on ``memory/**``: reply on the asked key, or on memory/stats|error for a wildcard."""
        path = key.removeprefix("memory/")
        answer = self.query(path, parameters)
        if "*" in key:
            key = "memory/error" if isinstance(answer, messages.ReplyError) else "memory/stats"
        return key, answer

    def close(self) -> None:
        self.store.close()
        if self.ignored:
            log.warning("memory: ignored %d unexpected messages", self.ignored)


def main(argv: list[str] | None = None) -> int:
    from procmem.bus import add_bus_args, bus_config_from_args, run_service
    from procmem.errors import ConfigError
    from procmem.persistence.store import MemoryStore

    parser = argparse.ArgumentParser(prog="procmem run memory", description=__doc__.split("\n\n")[0])
    add_bus_args(parser)
    parser.add_argument("--db", default="procmem-memory.sqlite3", help="SQLite memory database")
    parser.add_argument(
        "--recall",
        choices=("seed", "ordered"),
        default="seed",
        help="recall mode (default seed, the paper's)",
    )
    parser.add_argument("--top", type=int, default=TOP, help="candidates per recognition")
    parser.add_argument("--demo-limit", type=int, default=DEMO_LIMIT, help="executions per demonstration")
    args = parser.parse_args(argv)
    for flag, value in (("--top", args.top), ("--demo-limit", args.demo_limit)):
        if value < 1:
            raise ConfigError(flag, value, "must be at least 1")
    cfg = bus_config_from_args(args)

    def build() -> MemoryService:
        service = MemoryService(
            MemoryStore(args.db), mode=args.recall, demo_limit=args.demo_limit, top=args.top
        )
        return service

    return run_service(build, cfg)
