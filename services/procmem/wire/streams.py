"""Stream tags: which stream, which attempt at it, and which message in it a sample is.

A tag travels as the Zenoh attachment of a sample (the payload stays the message's bytes, so
recordings and outputs are unchanged): ``<stream>@<attempt>#<seq>``, with a trailing ``!`` when
the stream is lossless (a lockstep replay: every service keeps every one of its messages, whatever
its QoS mode). ``bus.serve`` copies the tag of the message it handles onto everything that message
causes (outputs, with their own seq, and the ack), so a stream's identity flows down the pipeline.

A stream is one recording pass of a replay, or one run of a camera; an attempt is one try at
playing it (a replay that had to rewind after a restart plays the same stream again, attempt + 1).
Services reset their per-stream state at the stream's first mark, so every attempt computes the
same outputs; a consumer drops a repeat by (key, stream, seq).
"""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True, slots=True)
class Tag:
    stream: str
    attempt: int = 0
    seq: int | None = None
    lossless: bool = False

    @property
    def run(self) -> str:
        """The stream and attempt: what acks and drop counts are relative to."""
        return f"{self.stream}@{self.attempt}"

    def text(self) -> str:
        seq = "" if self.seq is None else str(self.seq)
        return f"{self.run}#{seq}{'!' if self.lossless else ''}"

    def of(self, seq: int | None) -> Tag:
        """The same stream and attempt, for another message."""
        return replace(self, seq=seq)


def parse(text: str | None) -> Tag | None:
    """A tag from an attachment's text, or None (no attachment, or not a procmem tag)."""
    if not text or "@" not in text or "#" not in text:
        return None
    lossless = text.endswith("!")
    head, _, seq = text.removesuffix("!").rpartition("#")
    stream, _, attempt = head.rpartition("@")
    if not stream or not attempt.isdigit() or seq and not seq.isdigit():
        return None
    return Tag(stream, int(attempt), int(seq) if seq else None, lossless)
