"""``procmem run voting``: per-frame Observations -> Executions, with the demonstration marks in order.

Examples::

    procmem run voting                              # defaults measured in docs/voting.md
    procmem run voting --window-s 0.7 --min-duration-s 0.3 --namespace lab

Durations are seconds of capture time (the observations' stamps), so the same settings hold at
any frame rate and through dropped frames. The old frame-count flags (``--window``,
``--min-frames``) are refused with a line saying what to give instead.

Each Execution is published once, when it has ended. A DemoControl is held until the observation
of its ``frame_seq`` has been processed, then the open execution is closed and published and the
mark is forwarded on ``execution/demo``: the memory sees a demonstration's boundaries exactly where
they were. A mark with ``frame_seq`` -1 starts a new stream (seq numbering restarts). Observations
repeated or out of order, stamped no later than the previous one, or with a target outside its
objects, are dropped from the vote and counted; gaps in seq numbers and stamps are fine.
"""

from __future__ import annotations

import argparse
import collections
import logging
from collections.abc import Callable
from typing import Any

from procmem.adapters.observations import observed_label
from procmem.core.gaps import DEFAULT_MAX_GAP_S, GapTracker
from procmem.core.voting import DEFAULT_MIN_DURATION_S, DEFAULT_WINDOW_S, ExecutionVoter, Segment
from procmem.errors import ConfigError, SchemaError
from procmem.services.service import Output, Service
from procmem.services.voting_args import add_voting_args, voting_params
from procmem.wire import keys, messages, streams

log = logging.getLogger(__name__)
MAX_SECONDS = 10.0
"""Longest window or minimum duration accepted (no execution lasts that long)."""


class VotingService(Service):
    """Streams observations through an ``ExecutionVoter``; holds and forwards the demo marks."""

    name = "voting"
    inputs = (keys.OBSERVATION.suffix, keys.DEMO_CONTROL.suffix)
    outputs = (keys.EXECUTION, keys.EXECUTION_DEMO, keys.EXECUTION_GAPS)

    def __init__(
        self,
        *,
        window_s: float = DEFAULT_WINDOW_S,
        min_duration_s: float = DEFAULT_MIN_DURATION_S,
        max_gap_s: float = DEFAULT_MAX_GAP_S,
    ) -> None:
        if not max_gap_s >= 0:
            raise ConfigError("--max-gap-s", max_gap_s, "must be >= 0")
        if not 0 <= window_s <= MAX_SECONDS:
            raise ConfigError("--window-s", window_s, f"must be 0-{MAX_SECONDS} seconds")
        if not 0 <= min_duration_s <= MAX_SECONDS:
            raise ConfigError("--min-duration-s", min_duration_s, f"must be 0-{MAX_SECONDS} seconds")
        self.voter = ExecutionVoter(window_s=window_s, min_duration_s=min_duration_s)
        self.last_seq = -1
        """Seq of the last observation processed in the current stream (the ack watermark)."""
        self.last_stamp_ns: int | None = None
        """Stamp of the last observation voted on in the current stream."""
        self.held: collections.deque[messages.DemoControl] = collections.deque()
        self.controls = 0
        self.emitted = 0
        self.executions = 0
        self.dropped: collections.Counter[str] = collections.Counter()
        self.gaps = GapTracker(max_gap_s)
        self.in_demo = False
        self.reports = 0
        """MissingFrames published in the stream."""
        self.stream: streams.Tag | None = None
        """The tag of the current stream's first mark (None for untagged input)."""

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        add_voting_args(parser)
        parser.add_argument(
            "--max-gap-s",
            type=float,
            default=DEFAULT_MAX_GAP_S,
            help="longest stretch without frames a demonstration may have, seconds from the stamps; "
            f"longer gaps are reported and the memory does not learn it (default {DEFAULT_MAX_GAP_S})",
        )

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> VotingService:
        return cls(**voting_params(args), max_gap_s=args.max_gap_s)

    def handle(self, key: str, msg: messages.Observation | messages.DemoControl) -> list[Output]:
        if isinstance(msg, messages.Observation):
            out = self._observe(msg)
        elif msg.frame_seq >= 0:
            out = self._control(msg)
        else:
            return self._new_stream(msg)
        self.emitted += len(out)
        return out

    def ack(self, key: str, msg: Any) -> messages.Ack:
        return self.make_ack(frame_seq=self.last_seq, controls=self.controls, emitted=self.emitted)

    def _observe(self, obs: messages.Observation) -> list[Output]:
        if obs.seq <= self.last_seq:
            self._drop("repeated" if obs.seq == self.last_seq else "out_of_order", obs.seq)
            return []
        out = self._release(lambda c: c.frame_seq < obs.seq)  # marks before a frame that never came
        if self.in_demo:
            self.gaps.observe(obs.seq, obs.stamp_ns)
        try:
            label = observed_label(obs)
            if self.last_stamp_ns is not None and obs.stamp_ns <= self.last_stamp_ns:
                raise SchemaError("Observation", "stamp not after the previous frame's", "stamp_backwards")
            out += self._publish(self.voter.push(obs.seq, obs.stamp_ns, label))
            self.last_stamp_ns = obs.stamp_ns
        except SchemaError as exc:  # seen but unusable: a missing frame for the vote, not for the marks
            self._drop(exc.kind, obs.seq)
        self.last_seq = obs.seq
        return out + self._release(lambda c: c.frame_seq <= self.last_seq)

    def _control(self, control: messages.DemoControl) -> list[Output]:
        self.held.append(control)
        return self._release(lambda c: c.frame_seq <= self.last_seq)

    def _new_stream(self, mark: messages.DemoControl) -> list[Output]:
        """A mark with frame_seq -1: the frames that held marks wait for can no longer come, so they
        go now, in order; then every count starts afresh, so executions and acks are numbered within
        the stream (a replay rewound after a restart plays it again and gets the same numbers)."""
        before = self._release(lambda c: True) + self._publish(self.voter.flush())
        if self._replayed(mark):
            before = []  # the abandoned attempt's unfinished business: the new attempt redoes it
            self.held.clear()
        self.last_seq, self.controls, self.executions, self.reports = -1, 0, 0, 0
        self.dropped.clear()
        self.held.append(mark)
        out = self._release(lambda c: True)
        self.emitted = len(out)
        return before + out

    def _replayed(self, mark: messages.DemoControl) -> bool:
        """Whether ``mark`` starts another attempt at the stream of the messages before it."""
        now, before = self.current, self.stream
        self.stream = now
        return (
            now is not None
            and before is not None
            and now.stream == before.stream
            and now.attempt > before.attempt
        )

    def drops(self) -> dict[str, int]:
        return dict(self.dropped)

    def ack_rejected(self, key: str, msg: Any, seq: int | None) -> messages.Ack:
        """A rejected observation counts as seen (its frame is missing for the vote)."""
        if key == keys.OBSERVATION.suffix and seq is not None:
            self.last_seq = max(self.last_seq, seq)
        return self.ack(key, msg)

    def finish(self) -> list[Output]:
        """The end of the input (a recording played to its last frame): the open execution is
        closed and published and every held mark forwarded, as the next stream's first mark would."""
        out = self._release(lambda c: True) + self._publish(self.voter.flush())
        self.emitted += len(out)
        return out

    def _release(self, ready: Callable[[messages.DemoControl], bool]) -> list[Output]:
        """Forward held marks from the head while ``ready``, each after closing the open execution."""
        out: list[Output] = []
        while self.held and ready(self.held[0]):
            out += self._publish(self.voter.flush())
            self.last_stamp_ns = None
            mark = self.held.popleft()
            if mark.command == "end" and self.in_demo and self.gaps.missing:
                out.append((keys.EXECUTION_GAPS, self._missing(mark)))
            self.in_demo = mark.command == "start"
            self.gaps.reset()
            out.append((keys.EXECUTION_DEMO, mark))
            self.controls += 1
        return out

    def _missing(self, end: messages.DemoControl) -> messages.MissingFrames:
        report = messages.MissingFrames(
            seq=self.reports,
            stamp_ns=end.stamp_ns,
            task=end.task,
            frames=self.gaps.missing,
            longest_gap_s=self.gaps.longest_s,
            max_gap_s=self.gaps.max_gap_s,
        )
        self.reports += 1
        log.warning(
            "voting: demonstration %r missed %d frames (longest gap %.2f s > %.2f s)",
            end.task,
            report.frames,
            report.longest_gap_s,
            report.max_gap_s,
        )
        return report

    def _publish(self, segments: list[Segment]) -> list[Output]:
        out: list[Output] = []
        for s in segments:
            out.append((keys.EXECUTION, self._execution(s)))
            self.executions += 1
        return out

    def _execution(self, s: Segment) -> messages.Execution:
        return messages.Execution(
            seq=self.executions,
            stamp_ns=s.last_stamp_ns,
            object=s.label[0],
            action=s.label[1],
            first_seq=s.first_seq,
            last_seq=s.last_seq,
            first_stamp_ns=s.first_stamp_ns,
            last_stamp_ns=s.last_stamp_ns,
            frames=s.frames,
            vote_share=s.vote_share,
        )

    def _drop(self, kind: str, seq: int) -> None:
        self.dropped[kind] += 1
        if self.dropped[kind] == 1:
            log.warning(
                "voting: dropped an observation (%s, seq %d, last seq %d); counting further ones",
                kind,
                seq,
                self.last_seq,
            )

    def close(self) -> None:
        if self.dropped:
            log.info("voting: dropped observations %s", dict(self.dropped))


SERVICE = VotingService
