"""What a service is, without any transport: inputs, outputs and per-message logic.

A service module subclasses ``Service``; ``procmem.bus.serve`` runs it over Zenoh, and tests call
``handle`` directly. ``handle`` gets the key suffix a message came on (relative to the namespace)
and returns the messages to publish, with their topics, in order.
"""

from __future__ import annotations

from typing import Any, ClassVar

from procmem.wire import messages
from procmem.wire.keys import Topic

Output = tuple[Topic, Any]

FRAME_INDEXED: tuple[type[Any], ...] = (messages.Frame, messages.Hypotheses, messages.Observation)
"""Messages whose ``seq`` is the seq of the frame they describe."""


class Service:
    """Base class: subclasses set ``name``, ``inputs`` and ``outputs`` and implement ``handle``."""

    name: ClassVar[str]
    inputs: ClassVar[tuple[str, ...]]
    """Key expressions relative to ``procmem/<namespace>/``, e.g. ``"frame"`` or ``"execution/**"``."""
    outputs: ClassVar[tuple[Topic, ...]]
    queryable: ClassVar[str | None] = None
    """A key expression (relative) this service answers gets on, with ``answer``; None for none."""

    _acks: int = 0

    def handle(self, key: str, msg: Any) -> list[Output]:
        """Process one decoded input message; return what to publish."""
        raise NotImplementedError

    def ack(self, key: str, msg: Any) -> messages.Ack | None:
        """Progress after ``msg`` was handled (lockstep replay waits on the last stage's acks).

        The default suits a stage whose every input is frame-indexed: the watermark is that
        frame's seq. Stages that also take demonstration marks or executions override it.
        """
        if not isinstance(msg, FRAME_INDEXED):
            return None
        return self.make_ack(frame_seq=msg.seq)

    def make_ack(
        self, *, frame_seq: int, controls: int | None = None, emitted: int | None = None
    ) -> messages.Ack:
        """A numbered Ack from this service."""
        ack = messages.Ack(
            seq=self._acks, service=self.name, frame_seq=frame_seq, controls=controls, emitted=emitted
        )
        self._acks += 1
        return ack

    def answer(self, key: str, parameters: str) -> tuple[str, Any]:
        """Reply to a get on ``key`` (relative) with ``parameters``: (relative reply key, message).

        Called on a Zenoh thread, concurrently with ``handle``: guard shared state.
        """
        raise NotImplementedError

    def close(self) -> None:
        """Release resources when the service stops (optional)."""
