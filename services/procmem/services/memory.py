"""``procmem run memory``: the EM-ART procedural memory service (learn demonstrations, recognise tasks).

Examples::

    procmem run memory --db memory.sqlite3
    procmem run memory --db memory.sqlite3 --recall ordered --namespace lab
    procmem run memory --db memory.sqlite3 --params params.json   # from procmem memory tune

Inputs: ``execution/**`` (Executions and the DemoControl marks voting forwards, in order) and
``ack/voting``. Between ``start`` and ``end`` the executions are collected and learned as one
procedure named by the mark (same-name demonstrations are consolidated by sequence voting); outside
a demonstration each execution extends the recognition cue (``reset`` clears it) and a
TaskRecognition is published (with ``known``: whether the cue looks like a demonstrated task). A
queryable on ``memory/**`` answers ``procedures``, ``procedure/<id>``,
``recall?cue=obj:action,...[;mode=ordered]`` and ``stats``. ``--params`` takes the memory's settings
from a JSON object of ProceduralMemory parameters (what ``procmem memory tune`` writes).

The memory library itself (``ProceduralMemory``, ``FusionART``) is ``procmem.memory``; the bus and
the store are opened inside ``main``.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from procmem import settings
from procmem.adapters.memory import parse_query, procedure, procedure_list, task_recognition
from procmem.core.demonstration import (
    DEMO_LIMIT,
    DemonstrationSession,
    Event,
    Learn,
    Note,
    Pair,
    Recognize,
)
from procmem.core.emart import MODES, ProceduralMemory
from procmem.errors import ConfigError
from procmem.services.service import Output, Service
from procmem.wire import keys, messages

if TYPE_CHECKING:
    from procmem.persistence.store import MemoryStore

log = logging.getLogger(__name__)

TOP = 5
"""Candidates published per recognition."""
DEFAULT_DB = settings.MEMORY_DB


class MemoryService(Service):
    """Learns demonstrations into a ProceduralMemory persisted in a MemoryStore; recognises cues."""

    name = "memory"
    inputs = (keys.EXECUTION_STREAM, keys.ack_suffix("voting"))
    outputs = (keys.TASK_RECOGNIZED, keys.PROCEDURE_LEARNED, keys.PROCEDURE_REFUSED)
    queryable = "memory/**"

    def __init__(
        self,
        store: MemoryStore,
        *,
        params: dict[str, Any] | None = None,
        demo_limit: int = DEMO_LIMIT,
        top: int = TOP,
    ) -> None:
        from procmem.persistence.store import replay

        self.store, self.top = store, top
        self.memory = ProceduralMemory(**(params or {}))
        self.mode: messages.RecallMode | None = None
        """The recall mode of answers and queries naming none: the memory's own for each cue length."""
        self.demos = replay(store, self.memory)
        self.session = DemonstrationSession(demo_limit=demo_limit)
        self.lock = threading.Lock()
        self.processed = 0
        """Messages on the execution keys handled in the current stream (voting counts what it emits)."""
        self.pending: list[messages.Ack] = []
        self.learned = self.recognitions = 0
        self.cue_seq = 0
        """TaskRecognition seq: numbered within the stream, so a stream played again numbers alike."""
        self.stored = sum(map(len, self.demos.values()))
        self.missing: messages.MissingFrames | None = None
        """Voting's report that the open demonstration missed frames: it is not learned."""
        self.refused = 0
        log.info(
            "memory: %d procedures from %d demonstrations in %s",
            self.memory.n_procedures,
            sum(map(len, self.demos.values())),
            store.path,
        )

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--db", default=DEFAULT_DB, help=f"SQLite memory database (default {DEFAULT_DB})")
        parser.add_argument(
            "--recall", choices=MODES, help="recall mode (default: --params', else seed, the paper's)"
        )
        parser.add_argument(
            "--params", help="JSON file of ProceduralMemory parameters (procmem memory tune writes one)"
        )
        parser.add_argument(
            "--top", type=int, default=TOP, help=f"candidates per recognition (default {TOP})"
        )
        parser.add_argument(
            "--demo-limit",
            type=int,
            default=DEMO_LIMIT,
            help=f"executions per demonstration (default {DEMO_LIMIT})",
        )

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> MemoryService:
        from procmem.persistence.store import MemoryStore

        for flag, value in (("--top", args.top), ("--demo-limit", args.demo_limit)):
            if value < 1:
                raise ConfigError(flag, value, "must be at least 1")
        params = memory_params(args.params) if args.params else {}
        if args.recall:  # one mode for every cue length
            params["mode"] = args.recall
            if params.get("readout"):
                params["readout"] = [{k: v for k, v in r.items() if k != "mode"} for r in params["readout"]]
        return cls(MemoryStore(args.db), params=params, demo_limit=args.demo_limit, top=args.top)

    # -- messages -------------------------------------------------------------------------------

    def handle(
        self, key: str, msg: messages.Execution | messages.DemoControl | messages.MissingFrames | messages.Ack
    ) -> list[Output]:
        with self.lock:
            if isinstance(msg, messages.Ack):
                self.pending.append(msg)
                return []
            self.processed += 1
            if isinstance(msg, messages.MissingFrames):
                self.missing = msg
                return []
            if isinstance(msg, messages.Execution):
                events = self.session.execution((msg.object, msg.action), msg.stamp_ns)
            else:
                if msg.frame_seq < 0:  # a new stream: counting starts afresh, as voting's does
                    self.processed, self.cue_seq, self.refused, self.pending = 1, 0, 0, []
                if msg.command != "end":
                    self.missing = None
                events = self.session.mark(msg.command, msg.task, msg.stamp_ns)
            origin = f"{self.current.stream}/{key}#{self.current.seq}" if self.current is not None else None
            return [out for event in events for out in self._follow(event, origin)]

    def ack_rejected(self, key: str, msg: Any, seq: int | None) -> messages.Ack | None:
        """A rejected execution or mark was emitted by voting all the same: it counts as processed."""
        with self.lock:
            if not key.startswith("ack/"):
                self.processed += 1
        return self.ack(key, msg)

    def ack(self, key: str, msg: Any) -> messages.Ack | None:
        """Voting's watermark, once every message it had emitted by then was processed here."""
        with self.lock:
            done = None
            while self.pending and self.processed >= (self.pending[0].emitted or 0):
                done = self.pending.pop(0)
            if done is None:
                return None
            return self.make_ack(frame_seq=done.frame_seq, controls=done.controls)

    def _follow(self, event: Event, origin: str | None) -> list[Output]:
        if isinstance(event, Note):
            log.warning("memory: %s", event.text)
            return []
        if isinstance(event, Recognize):
            rec = self.recognition(event.cue, seq=self.cue_seq, stamp_ns=event.stamp_ns, mode=self.mode)
            self.cue_seq += 1
            self.recognitions += 1
            return [(keys.TASK_RECOGNIZED, rec)]
        if self.missing is not None:
            return [(keys.PROCEDURE_REFUSED, self._refuse(event))]
        if origin is not None and self.store.has_origin(origin):
            log.info("memory: %r from %s is stored already (its stream was played again)", event.name, origin)
            return []  # announced when it was stored (the commit comes before the announcement)
        return [(keys.PROCEDURE_LEARNED, self._learn(event, origin))]

    def _refuse(self, demo: Learn) -> messages.MissingFrames:
        """Nothing is learned from data that did not arrive: say so in the log and on the bus."""
        assert self.missing is not None
        report = dataclasses.replace(self.missing, seq=self.refused, stamp_ns=demo.stamp_ns, task=demo.name)
        self.missing = None
        self.refused += 1
        log.warning(
            "memory: demonstration %r not learned: %d frames missing (longest gap %.2f s > %.2f s)",
            demo.name,
            report.frames,
            report.longest_gap_s,
            report.max_gap_s,
        )
        return report

    def _learn(self, demo: Learn, origin: str | None) -> messages.ProcedureLearned:
        from procmem.persistence.store import Demonstration, procedure_row

        before = self.memory.n_procedures
        seqs = [*self.demos.get(demo.name, []), demo.executions]
        j = self.memory.consolidate(seqs, demo.name)
        row = procedure_row(self.memory, j)
        self.store.record(Demonstration(demo.name, demo.executions, demo.stamp_ns, origin), [row])
        self.demos[demo.name] = seqs
        self.learned += 1
        self.stored += 1
        return messages.ProcedureLearned(
            seq=self.stored - 1,
            stamp_ns=demo.stamp_ns,
            procedure_id=j,
            name=row.name,
            sequence=[list(p) for p in row.sequence],
            demonstrations=max(row.demonstrations, 1),
            created=self.memory.n_procedures > before,
        )

    # -- answers --------------------------------------------------------------------------------

    def recognition(
        self, cue: list[Pair], *, seq: int, stamp_ns: int, mode: messages.RecallMode | None
    ) -> messages.TaskRecognition:
        """Rank the procedures against ``cue``; the best one's full and remaining sequences."""
        return task_recognition(self.memory, cue, seq=seq, stamp_ns=stamp_ns, mode=mode, top=self.top)

    def query(self, path: str, params: str) -> Any:
        """The answer to ``memory/<path>?<params>``: a message, or ReplyError."""
        with self.lock:
            q = parse_query(path, params, self.mode)
            if isinstance(q, messages.ReplyError):
                return q
            if q.kind == "procedures":
                return procedure_list(self.memory)
            if q.kind == "procedure":
                if int(q.procedure) >= self.memory.n_procedures:
                    return messages.ReplyError(error=f"no procedure {q.procedure!r}")
                return procedure(self.memory, int(q.procedure))
            if q.kind == "recall":
                return self.recognition(q.cue, seq=0, stamp_ns=0, mode=q.mode)
            return messages.MemoryStats(
                procedures=self.memory.n_procedures,
                executions=self.memory.n_executions,
                objects=list(self.memory.objects_),
                actions=list(self.memory.actions_),
                learned=self.learned,
                recognitions=self.recognitions,
            )

    def answer(self, key: str, parameters: str) -> tuple[str, Any]:
        """Gets on ``memory/**``: reply on the asked key, or on memory/stats|error for a wildcard."""
        path = key.removeprefix("memory/")
        answer = self.query(path, parameters)
        if "*" in key:
            key = "memory/error" if isinstance(answer, messages.ReplyError) else "memory/stats"
        return key, answer

    def close(self) -> None:
        self.store.close()


def memory_params(path: str) -> dict[str, Any]:
    """The ProceduralMemory parameters in a JSON file; ConfigError unless they make a memory."""
    import json

    try:
        params = json.loads(Path(path).read_text())
    except OSError as exc:
        raise ConfigError("--params", path, f"cannot read ({exc.strerror})") from None
    except ValueError as exc:
        raise ConfigError("--params", path, f"not JSON ({exc})") from None
    if not isinstance(params, dict):
        raise ConfigError("--params", path, "not a JSON object of ProceduralMemory parameters")
    for key in ("gamma_f2", "rho_f2"):  # tuples in the signature, lists in JSON
        if isinstance(params.get(key), list):
            params[key] = tuple(params[key])
    try:
        ProceduralMemory(**params)
    except (TypeError, ValueError) as exc:
        raise ConfigError("--params", path, str(exc)) from None
    return params


SERVICE = MemoryService
