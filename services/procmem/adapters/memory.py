"""The memory's queries and answers: ``memory/<path>?<params>`` parsed, ProceduralMemory read out as messages."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from procmem.core.emart import MODES, ProceduralMemory
from procmem.wire import messages

Pair = tuple[str, str]
QUERIES = "procedures, procedure/<id>, recall?cue=..., stats"


@dataclass(frozen=True, slots=True)
class Query:
    """One parsed get on ``memory/**``."""

    kind: Literal["procedures", "procedure", "recall", "stats"]
    procedure: str = ""
    """The id asked for, as written (digits)."""
    cue: list[Pair] = field(default_factory=list)
    mode: messages.RecallMode | None = "seed"
    """None: the memory's own recall mode for the cue's length."""


def parse_query(path: str, parameters: str, mode: messages.RecallMode | None) -> Query | messages.ReplyError:
    """``path`` relative to ``memory/``; ``parameters`` ``k=v`` joined by ``;`` or ``&``; ``mode``
    is the recall mode when the query names none (None: the memory's own for the cue's length)."""
    args = dict(p.partition("=")[::2] for p in parameters.replace("&", ";").split(";") if p)
    if path in ("procedures", "stats"):
        return Query(path)  # type: ignore[arg-type]
    if path.startswith("procedure/"):
        ident = path.removeprefix("procedure/")
        if not ident.isdigit():
            return messages.ReplyError(error=f"no procedure {ident!r}")
        return Query("procedure", procedure=ident)
    if path == "recall":
        return _recall(args, mode)
    return messages.ReplyError(error=f"unknown memory query {path!r}: use {QUERIES}")


def _recall(args: dict[str, str], default: messages.RecallMode | None) -> Query | messages.ReplyError:
    if "cue" not in args:
        return messages.ReplyError(error="recall needs cue=object:action,object:action,...")
    mode = args.get("mode", default)
    if mode is not None and mode not in MODES:
        return messages.ReplyError(error=f"mode must be one of {', '.join(MODES)}, not {mode!r}")
    cue: list[Pair] = []
    for item in filter(None, args["cue"].split(",")):
        obj, sep, act = item.rpartition(":")
        if not sep or not obj or not act:
            return messages.ReplyError(error=f"cue item {item!r} is not object:action")
        cue.append((obj, act))
    return Query("recall", cue=cue, mode=mode)  # type: ignore[arg-type]


def task_recognition(
    memory: ProceduralMemory,
    cue: list[Pair],
    *,
    seq: int,
    stamp_ns: int,
    mode: messages.RecallMode | None,
    top: int,
) -> messages.TaskRecognition:
    """Rank the procedures against ``cue``; the best one's full and remaining sequences; known or new.

    ``mode`` None: the memory's own for the cue's length (``ProceduralMemory.recall_params``).
    """
    found = memory.recognize(cue, mode=mode, top=top)
    best = found[0] if found else None
    return messages.TaskRecognition(
        seq=seq,
        stamp_ns=stamp_ns,
        mode=mode or memory.recall_params(len(cue))["mode"],
        cue=[list(p) for p in cue],
        candidates=[
            messages.Candidate(
                procedure_id=c.procedure_id, name=c.name, activation=c.activation, match=c.match
            )
            for c in found
        ],
        procedure_id=best.procedure_id if best else None,
        name=best.name if best else None,
        sequence=[list(p) for p in memory.recall(best.procedure_id)] if best else [],
        remaining=[list(p) for p in best.remaining] if best else [],
        known=memory.known(cue, mode=mode),
    )


def procedure(memory: ProceduralMemory, j: int) -> messages.Procedure:
    return messages.Procedure(
        procedure_id=j,
        name=memory.names_[j],
        sequence=[list(p) for p in memory.recall(j)],
        demonstrations=memory.demonstrations_[j],
    )


def procedure_list(memory: ProceduralMemory) -> messages.ProcedureList:
    return messages.ProcedureList(procedures=[procedure(memory, j) for j in range(memory.n_procedures)])
