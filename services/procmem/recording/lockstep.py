"""Credit-based flow control for lockstep replay, driven only by the pipeline's acks.

The replayer tags every sample with its stream run (``wire.streams``: one stream per file pass,
lossless, attempt 0, 1, ...) and publishes frame n+W only once the terminal service's Ack for that
run says ``frame_seq >= seq(frame n)``; at the end of each file it waits for the last frame and,
when the terminal counts marks, for every DemoControl of the file. There are no sleeps: waits end
when an ack arrives.

Lossless is checked, not hoped: every service's acks report what it dropped in the run, by reason,
and the first non-empty report fails the replay (``LossError``, one line naming the service and the
count). Restarts are normal: when a pipeline service's liveliness token goes (a crash, a SIGKILL,
the router lost) the wait ends with ``Rewind``; once every watched service is back the file is
played again from its start as the next attempt of the same stream, and since every service
starts its per-stream state afresh at the stream's first mark, the outputs are the same. A run
with no ack for ``RESEND_S`` is rewound too (something was lost without any token going); the
stall timeout remains the deadlock guard.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable
from typing import Any

from procmem.bus import Bus
from procmem.errors import LossError, SchemaError, TransportError
from procmem.wire import codec, keys, streams
from procmem.wire.messages import Ack

STOP_CHECK_S = 0.25
"""How often a wait looks at the stop event (Ctrl-C); it never decides anything about acks."""
RESEND_S = 10.0
"""A run whose terminal acknowledged nothing for this long is played again (a message was lost)."""
REWINDS = 5
"""Attempts at one file beyond the first before the replay gives up."""


class Stopped(Exception):
    """The replay was asked to stop while it waited for an ack."""


class Rewind(Exception):
    """A service restarted (or the run went silent): play the file again from its start."""


def terminal_service(bus: Bus, ack_from: str | None, wait_s: float = 0.0) -> str:
    """The service whose acks gate the replay: ``ack_from``, or the most downstream alive one.

    Waits up to ``wait_s`` for one to be alive (a router restarting, a link coming back)."""
    deadline = time.monotonic() + wait_s
    while True:
        alive = bus.alive_services()
        wanted = (ack_from,) if ack_from is not None else keys.downstream_first()
        found = next((name for name in wanted if name in alive), None)
        if found is not None:
            return found
        if time.monotonic() >= deadline:
            break
    if ack_from is not None:
        raise TransportError(
            f"lockstep: --ack-from {ack_from} is not alive in namespace {bus.cfg.namespace} "
            f"(alive: {', '.join(sorted(alive)) or 'none'})"
        )
    raise TransportError(
        f"lockstep: none of {', '.join(keys.downstream_first())} is alive in namespace "
        f"{bus.cfg.namespace}; start the pipeline first or pass --ack-from SERVICE"
    )


class AckGate:
    """Every pipeline service's acks for the current run, waits on the terminal's, and the liveliness
    of the services the terminal depends on."""

    def __init__(self, bus: Bus, service: str, stall_timeout_s: float, stop: threading.Event) -> None:
        self.service, self.stall_timeout_s, self.stop = service, stall_timeout_s, stop
        self._bus = bus
        self._cond = threading.Condition()
        self._acks = 0
        self._run: str | None = None
        self._last: dict[str, Ack] = {}
        """The latest ack of the current run, per service."""
        self.counts_controls = keys.takes_marks(service)
        self._file_controls = 0
        self._pending: collections.deque[int] = collections.deque()
        self._last_frame = -1
        ns = bus.cfg.namespace
        stages = keys.SERVICES[1 : keys.SERVICES.index(service) + 1] if service in keys.SERVICES else ()
        self.watched = {*stages, service}
        """The stages up to the terminal (by service: every replica of a scaled one counts): if one of
        them goes, the run is played again. Not filtered by a liveliness get (one sometimes answers
        nothing at once, and that file then went unwatched): a stage that never ran sends no DELETE,
        so it never counts as gone."""
        self._gone: set[str] = set()
        self._ack_sub = bus.listen(keys.ack_key(ns, "*"), lambda _k, p, e: self._on_ack(p, e))
        session = bus.session
        assert session is not None, "bus is not open"
        session.liveliness().declare_subscriber(keys.alive_key(ns, "*"), self._on_token, history=True)

    def _check_answers(self, bus: Bus, key: str) -> None:
        """The terminal answers on its ack key (with its last Ack, or a ReplyError before one)."""
        if not bus.query(key):
            raise TransportError(
                f"lockstep: {self.service} does not answer on {key}; is it a procmem service?"
            )

    def _on_ack(self, payload: bytes, encoding: str) -> None:
        try:
            ack = codec.decode(payload, encoding, expected=Ack)
        except SchemaError:
            return
        with self._cond:
            if ack.stream is None or ack.stream != self._run:
                return  # another run's: an earlier attempt, or someone else's replay
            self._last[ack.service] = ack
            if ack.service == self.service:
                self._acks += 1
                if ack.controls is not None:  # it counts marks, whatever the key table says
                    self.counts_controls = True
            self._cond.notify_all()

    def _on_token(self, sample: Any) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._cond:
            if keys.service_of(name) not in self.watched:
                return
            if sample.kind == sample.kind.DELETE:
                self._gone.add(name)
            else:
                self._gone.discard(name)
            self._cond.notify_all()

    def close(self) -> None:
        """Stop listening to acks. The liveliness subscriber stays until the session closes (it
        ignores tokens once closed): undeclaring one left later liveliness gets of the session
        answering nothing (zenoh 1.x)."""
        self._ack_sub.undeclare()
        with self._cond:
            self.watched = set()

    def start_run(self, tag: streams.Tag) -> None:
        """A file (or another attempt at it) begins: only this run's acks speak about its frames."""
        with self._cond:
            self._run = tag.run
            self._last.clear()
        self._pending.clear()
        self._last_frame = -1
        self._file_controls = 0

    def restored(self) -> None:
        """Block until every watched service holds its token again (after a Rewind)."""
        with self._cond:
            since = time.monotonic()
            while self._gone:
                if self.stop.is_set():
                    raise Stopped
                self._cond.wait(STOP_CHECK_S)
                if time.monotonic() - since >= self.stall_timeout_s:
                    raise TransportError(
                        f"lockstep: {', '.join(sorted(self._gone))} did not come back within "
                        f"{self.stall_timeout_s:g} s; restart it (procmem up restarts crashed services)"
                    )

    def _terminal(self) -> Ack | None:
        return self._last.get(self.service)

    def _watermark(self) -> int:
        last = self._terminal()
        return last.frame_seq if last is not None else -1

    def _controls(self) -> int:
        last = self._terminal()
        return (last.controls or 0) if last is not None else 0

    def _check_losses(self) -> None:
        for ack in self._last.values():
            if ack.dropped:
                total = sum(ack.dropped.values())
                reasons = ", ".join(f"{reason} {n}" for reason, n in sorted(ack.dropped.items()))
                raise LossError(
                    f"lockstep: {ack.service} dropped {total} message{'s' * (total != 1)} of this replay "
                    f"({reasons}); its outputs are incomplete, so the replay stops here"
                )

    def _wait(self, done: Callable[[], bool], what: str) -> None:
        with self._cond:
            seen, since = self._acks, time.monotonic()
            while True:
                self._check_losses()
                if done():
                    return
                if self.stop.is_set():
                    raise Stopped
                if self._gone:
                    raise Rewind(f"{', '.join(sorted(self._gone))} went away")
                self._cond.wait(STOP_CHECK_S)
                if self._acks != seen:
                    seen, since = self._acks, time.monotonic()
                elif time.monotonic() - since >= min(RESEND_S, self.stall_timeout_s):
                    if self.stall_timeout_s > RESEND_S:
                        raise Rewind(
                            f"no ack from {self.service} for {RESEND_S:g} s while waiting for {what}"
                        )
                    raise self._stalled(what)

    def _stalled(self, what: str) -> TransportError:
        """The deadlock guard's one line: what was awaited, the last ack, who upstream is gone."""
        last = self._terminal()
        state = f"frame_seq={last.frame_seq}, controls={last.controls}" if last else "none"
        alive = {keys.service_of(name) for name in self._bus.alive_services()}
        missing = sorted(s for s in self.watched if s not in alive)
        cause = (
            f"not alive: {', '.join(missing)}"
            if missing
            else f"did {self.service} or a stage before it reject that input?"
        )
        return TransportError(
            f"lockstep: no ack from {self.service} for {self.stall_timeout_s:g} s while waiting for {what} "
            f"(last ack: {state}); {cause}"
        )

    def _reached(self, seq: int) -> Callable[[], bool]:
        return lambda: self._watermark() >= seq

    def before_frame(self, seq: int, window: int) -> None:
        """Block until frame ``seq`` may be published (at most ``window`` frames unacknowledged)."""
        while len(self._pending) >= window:
            oldest = self._pending[0]
            self._wait(self._reached(oldest), f"frame {oldest}")
            while self._pending and self._pending[0] <= self._watermark():
                self._pending.popleft()
        self._pending.append(seq)
        self._last_frame = seq

    def sent_control(self, frame_seq: int) -> None:
        """Count a published DemoControl; a new-stream mark (-1) is waited for before any frame.

        Voting resets its seq tracking on such a mark; it takes marks and observations on two
        subscriptions, so without this wait frame 0's observation could overtake the mark.
        """
        self._file_controls += 1
        if frame_seq == -1 and self.counts_controls:
            self._wait_controls()

    def _wait_controls(self) -> None:
        target = self._file_controls
        self._wait(lambda: self._controls() >= target, f"demonstration mark {target} to be handled")

    def drain(self) -> None:
        """Block until the terminal has finished every frame and mark published so far."""
        last = self._last_frame
        if last >= 0:
            self._wait(self._reached(last), f"the last frame ({last})")
        if self.counts_controls and self._file_controls:
            self._wait_controls()
        with self._cond:
            self._check_losses()
