"""What a service is, without any transport: its flags, inputs, outputs and per-message logic.

A service module subclasses ``Service`` and names the class ``SERVICE``; ``procmem run <name>``
parses its flags and ``procmem.bus.run_service`` runs it over Zenoh, and tests call ``handle``
directly. ``handle`` gets the key suffix a message came on (relative to the namespace), already
decoded as the type that key carries, and returns the messages to publish, with their topics, in
order. A service without inputs (capture, the router) publishes from ``produce`` instead.
"""

from __future__ import annotations

import argparse
import threading
from collections.abc import Callable
from typing import Any, ClassVar

from procmem import settings
from procmem.wire import keys, messages, streams
from procmem.wire.keys import QosMode, Topic

Output = tuple[Topic, Any]
Publish = Callable[[Topic, Any], None]

FRAME_INDEXED: tuple[type[Any], ...] = (messages.Frame, messages.Hypotheses, messages.Observation)
"""Messages whose ``seq`` is the seq of the frame they describe."""


class Service:
    """Base class: subclasses set ``name``, ``inputs`` and ``outputs`` and implement ``handle``
    (or, without inputs, ``produce``)."""

    name: ClassVar[str]
    inputs: ClassVar[tuple[str, ...]] = ()
    """Key expressions relative to ``procmem/<namespace>/``, e.g. ``"frame"`` or ``"execution/**"``."""
    outputs: ClassVar[tuple[Topic, ...]] = ()
    queryable: ClassVar[str | None] = None
    """A key expression (relative) this service answers gets on, with ``answer``; None for none."""
    qos: ClassVar[QosMode] = "deterministic"
    """The QoS mode when neither ``--qos`` nor ``$PROCMEM_QOS`` gives one."""

    _acks: int = 0
    instance: str | None = None
    """The name of this process when it is one of several replicas, else None: the service's
    ``name``. A replica holds its own liveliness token and publishes its own acks under it."""
    current: streams.Tag | None = None
    """The stream tag of the message being handled (``serve`` sets it; None when untagged)."""

    # -- as a process -----------------------------------------------------------------------------

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """The process's own flags (the bus flags are added for every service)."""

    @classmethod
    def bus_config(cls, args: argparse.Namespace) -> settings.BusConfig:
        """How this process reaches the bus, from the bus flags and the environment."""
        return settings.bus_config_from_args(args, qos=cls.qos)

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> Service:
        """The service its parsed flags describe; models and databases are opened (and checked) here."""
        return cls()

    # -- per message ------------------------------------------------------------------------------

    def handle(self, key: str, msg: Any) -> list[Output]:
        """Process one decoded input message; return what to publish."""
        raise NotImplementedError

    @property
    def process(self) -> str:
        """This process's name: ``instance`` for a replica, else ``name``."""
        return self.instance or self.name

    def takes(self, key: str, seq: int) -> bool:
        """Whether this process handles the message numbered ``seq`` on ``key`` (a replica takes only
        its share of the frames; ``serve`` skips the others before decoding them when their stream
        tag carries the seq)."""
        return True

    def ack(self, key: str, msg: Any) -> messages.Ack | None:
        """Progress after ``msg`` was handled (lockstep replay waits on the last stage's acks).

        The default suits a stage whose every input is frame-indexed: the watermark is that
        frame's seq. Stages that also take demonstration marks or executions override it.
        """
        if not isinstance(msg, FRAME_INDEXED):
            return None
        return self.make_ack(frame_seq=msg.seq)

    def ack_rejected(self, key: str, msg: Any, seq: int | None) -> messages.Ack | None:
        """Progress after the message on ``key`` was rejected (``msg`` if it decoded, its ``seq`` if
        readable): by default a frame-indexed input is acknowledged as if handled, so lockstep moves
        on, and its loss shows in the ack's ``dropped``. Stateful stages override it."""
        if seq is None or keys.message_on(key) not in FRAME_INDEXED:
            return None
        return self.make_ack(frame_seq=seq)

    def drops(self) -> dict[str, int]:
        """This service's own count of inputs it dropped in the current stream, by reason."""
        return {}

    def make_ack(
        self, *, frame_seq: int, controls: int | None = None, emitted: int | None = None
    ) -> messages.Ack:
        """A numbered Ack from this service."""
        ack = messages.Ack(
            seq=self._acks,
            service=self.process,
            frame_seq=frame_seq,
            controls=controls,
            emitted=emitted,
            stream=None,
            qos="deterministic",
            dropped={},
        )
        self._acks += 1
        return ack

    def answer(self, key: str, parameters: str) -> tuple[str, Any]:
        """Reply to a get on ``key`` (relative) with ``parameters``: (relative reply key, message).

        Called on a Zenoh thread, concurrently with ``handle``: guard shared state.
        """
        raise NotImplementedError

    def produce(self, publish: Publish, stop: threading.Event) -> None:
        """A service without inputs publishes from here until it is done or ``stop`` is set; the
        default holds the session (and its liveliness token) until stopped."""
        stop.wait()

    def close(self) -> None:
        """Release resources when the service stops (optional)."""
