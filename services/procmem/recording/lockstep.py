"""Credit-based flow control for lockstep replay, driven only by the pipeline's acks.

The replayer publishes frame n+W only once the terminal service's Ack says ``frame_seq >=
seq(frame n)``; at the end of each file it waits for the last frame and, when the terminal
counts marks, for every DemoControl it published. There are no sleeps: waits end when an ack
arrives. The stall timeout is only a deadlock guard (a service died or rejected a frame).
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable

from procmem.bus import Bus
from procmem.errors import SchemaError, TransportError
from procmem.wire import codec, keys
from procmem.wire.messages import Ack, ReplyError

STOP_CHECK_S = 0.25
"""How often a wait looks at the stop event (Ctrl-C); it never decides anything about acks."""


class Stopped(Exception):
    """The replay was asked to stop while it waited for an ack."""


def terminal_service(bus: Bus, ack_from: str | None) -> str:
    """The service whose acks gate the replay: ``ack_from``, or the most downstream alive one."""
    alive = bus.alive_services()
    if ack_from is not None:
        if ack_from not in alive:
            raise TransportError(
                f"lockstep: --ack-from {ack_from} is not alive in namespace {bus.cfg.namespace} "
                f"(alive: {', '.join(sorted(alive)) or 'none'})"
            )
        return ack_from
    for name in keys.downstream_first():
        if name in alive:
            return name
    raise TransportError(
        f"lockstep: none of {', '.join(keys.downstream_first())} is alive in namespace "
        f"{bus.cfg.namespace}; start the pipeline first or pass --ack-from SERVICE"
    )


class AckGate:
    """The terminal service's acks as they arrive, and waits on them with a deadlock guard."""

    def __init__(self, bus: Bus, service: str, stall_timeout_s: float, stop: threading.Event) -> None:
        self.service, self.stall_timeout_s, self.stop = service, stall_timeout_s, stop
        self._bus = bus
        self._cond = threading.Condition()
        self._acks = 0
        self._last: Ack | None = None
        self._mark = 0
        key = keys.ack_key(bus.cfg.namespace, service)
        self._sub = bus.listen(key, lambda _key, payload, encoding: self._on_ack(payload, encoding))
        baseline = self._baseline(bus, key)
        self.base_controls = (baseline.controls or 0) if baseline is not None else 0
        known = baseline.controls is not None if baseline is not None else None
        # before its first ack, whether a service counts marks follows from what it subscribes to
        self.counts_controls = keys.takes_marks(service) if known is None else known
        self.controls_sent = 0
        self._file_controls = 0
        self._pending: collections.deque[int] = collections.deque()
        self._last_frame = -1

    def _baseline(self, bus: Bus, key: str) -> Ack | None:
        """The terminal's last Ack before this replay (a ReplyError means none yet)."""
        for msg in bus.query(key):
            if isinstance(msg, Ack):
                return msg
            if isinstance(msg, ReplyError):
                return None
        raise TransportError(f"lockstep: {self.service} does not answer on {key}; is it a procmem service?")

    def _on_ack(self, payload: bytes, encoding: str) -> None:
        try:
            ack = codec.decode(payload, encoding, expected=Ack)
        except SchemaError:
            return
        with self._cond:
            self._acks += 1
            self._last = ack
            if ack.controls is not None:
                self.counts_controls = True
            self._cond.notify_all()

    def close(self) -> None:
        self._sub.undeclare()

    def new_stream(self) -> None:
        """A new file begins: only acks from now on speak about its frames (seq restarts)."""
        with self._cond:
            self._mark = self._acks
        self._pending.clear()
        self._last_frame = -1
        self._file_controls = 0

    def _watermark(self) -> int:
        return self._last.frame_seq if self._last is not None and self._acks > self._mark else -1

    def _controls(self) -> int:
        return (self._last.controls or 0) if self._last is not None else 0

    def _wait(self, done: Callable[[], bool], what: str) -> None:
        with self._cond:
            seen, since = self._acks, time.monotonic()
            while not done():
                if self.stop.is_set():
                    raise Stopped
                self._cond.wait(STOP_CHECK_S)
                if self._acks != seen:
                    seen, since = self._acks, time.monotonic()
                elif time.monotonic() - since >= self.stall_timeout_s and not done():
                    raise self._stalled(what)

    def _stalled(self, what: str) -> TransportError:
        """The deadlock guard's one line: what was awaited, the last ack, who upstream is gone."""
        last = self._last
        state = f"frame_seq={last.frame_seq}, controls={last.controls}" if last else "none"
        alive = self._bus.alive_services()
        upstream = (
            keys.SERVICES[1 : keys.SERVICES.index(self.service)] if self.service in keys.SERVICES else ()
        )
        missing = [s for s in (*upstream, self.service) if s not in alive]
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
        self.controls_sent += 1
        self._file_controls += 1
        if frame_seq == -1 and self.counts_controls:
            self._wait_controls()

    def _wait_controls(self) -> None:
        target = self.base_controls + self.controls_sent
        self._wait(lambda: self._controls() >= target, f"demonstration mark {target} to be handled")

    def drain(self) -> None:
        """Block until the terminal has finished every frame and mark published so far."""
        last = self._last_frame
        if last >= 0:
            self._wait(self._reached(last), f"the last frame ({last})")
        if self.counts_controls and self._file_controls:
            self._wait_controls()
