"""The demonstrator's session: which executions are a demonstration to learn and which a cue.

Between a ``start`` and an ``end`` mark the executions are collected and, at the end, learned as
one demonstration named by the mark; outside a demonstration each execution extends the
recognition cue (``reset`` clears it). A demonstration that reaches ``demo_limit`` executions
without an end is learned there and the rest of it, up to its end mark, is ignored. Pure: the
memory service turns the events into learning, recognitions and log lines.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Pair = tuple[str, str]
Command = Literal["start", "end", "reset"]

DEMO_LIMIT = 64
"""Executions kept per demonstration; a demonstration that never ends is cut here."""
CUE_LIMIT = 64
"""Executions kept in the recognition cue (the oldest are dropped)."""


@dataclass(frozen=True, slots=True)
class Learn:
    """A demonstration ended: learn ``executions`` as (a demonstration of) procedure ``name``."""

    name: str
    executions: list[Pair]
    stamp_ns: int


@dataclass(frozen=True, slots=True)
class Recognize:
    """The cue grew: recognise the task from ``cue``."""

    cue: list[Pair]
    stamp_ns: int


@dataclass(frozen=True, slots=True)
class Note:
    """Something the demonstrator did that was ignored or cut, said in words."""

    text: str


Event = Learn | Recognize | Note


class DemonstrationSession:
    """The state between marks; ``execution`` and ``mark`` return what follows from each input."""

    def __init__(self, *, demo_limit: int = DEMO_LIMIT, cue_limit: int = CUE_LIMIT) -> None:
        self.demo_limit, self.cue_limit = demo_limit, cue_limit
        self.demo: list[Pair] | None = None
        """The demonstration being collected, None outside one."""
        self.name = ""
        self.cut = False
        """The current demonstration reached ``demo_limit``: ignore executions until its end."""
        self.cue: list[Pair] = []

    def execution(self, pair: Pair, stamp_ns: int) -> list[Event]:
        if self.demo is not None:
            if len(self.demo) < self.demo_limit:
                self.demo.append(pair)
                if len(self.demo) == self.demo_limit:
                    self.cut = True
                    note = Note(
                        f"demonstration {self.name!r} reached {self.demo_limit} executions without an end; "
                        "learning it now"
                    )
                    return [note, *self._end(stamp_ns)]
            return []
        if self.cut:  # executions of a cut demonstration, until its end mark
            return []
        self.cue = [*self.cue, pair][-self.cue_limit :]
        return [Recognize(self.cue, stamp_ns)]

    def mark(self, command: Command, task: str, stamp_ns: int) -> list[Event]:
        if command == "end":
            if self.demo is None:
                out: list[Event] = [] if self.cut else [Note(f"end of {task!r} without a start; ignored")]
                self.cut = False
                return out
            return self._end(stamp_ns)
        out = [Note(f"demonstration {self.name!r} never ended; discarded")] if self.demo else []
        self.demo, self.cut = None, False
        if command == "start":
            self.demo, self.name = [], task
        else:
            self.cue = []
        return out

    def _end(self, stamp_ns: int) -> list[Event]:
        demo, name = self.demo or [], self.name
        self.demo = None
        if not demo:
            return [Note(f"empty demonstration of {name!r} ignored")]
        return [Learn(name, demo, stamp_ns)]
