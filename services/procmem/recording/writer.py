"""An MCAP writer that always finishes its file: one channel per Zenoh key, verbatim bus bytes.

Each channel has message encoding ``msgpack``, the message's JSON Schema as its schema
(encoding ``jsonschema``), and metadata ``zenoh_key``, ``zenoh_encoding`` and ``schema``
(``Name/major``). Chunks are zstd-compressed and indexed; the summary is written on ``finish``.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from procmem.errors import RecordingError
from procmem.wire import codec, messages, schema

PROFILE = "procmem"
CHUNK_SIZE = 4 * 1024 * 1024


class RecordingWriter:
    """Context manager around ``mcap.writer.Writer``; channels and schemas are registered lazily."""

    def __init__(self, path: str | Path, *, chunk_size: int = CHUNK_SIZE) -> None:
        self.path = Path(path)
        try:
            self._stream: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in finish()
        except OSError as exc:
            raise RecordingError(f"cannot write {self.path}: {exc.strerror}") from None
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="procmem")
        self._channels: dict[str, tuple[int, str]] = {}
        self._schemas: dict[str, int] = {}
        self._finished = False

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.finish()

    def _channel(self, key: str, encoding: str) -> int:
        known = self._channels.get(key)
        if known is not None:
            if known[1] != encoding:
                raise RecordingError(f"{key}: encoding changed from {known[1]} to {encoding}")
            return known[0]
        name, major = codec.parse_encoding(encoding)
        cls = messages.BY_SCHEMA.get(name)
        if cls is None:
            raise RecordingError(f"{key}: unknown message type {name}")
        ref = f"{name}/{major}"
        if ref not in self._schemas:
            self._schemas[ref] = self._writer.register_schema(
                name=ref, encoding="jsonschema", data=schema.schema_text(cls).encode()
            )
        channel_id = self._writer.register_channel(
            topic=key,
            message_encoding="msgpack",
            schema_id=self._schemas[ref],
            metadata={"zenoh_key": key, "zenoh_encoding": encoding, "schema": ref},
        )
        self._channels[key] = (channel_id, encoding)
        return channel_id

    def write(
        self,
        key: str,
        payload: bytes,
        encoding: str,
        *,
        log_time_ns: int,
        publish_time_ns: int,
        sequence: int = 0,
    ) -> None:
        """Append the exact bytes seen on ``key``."""
        channel_id = self._channel(key, encoding)
        self._writer.add_message(
            channel_id, log_time=log_time_ns, data=payload, publish_time=publish_time_ns, sequence=sequence
        )

    def write_message(self, key: str, msg: Any, *, log_time_ns: int) -> None:
        """Encode and append a message; publish time and sequence come from its stamp and seq."""
        payload, encoding = codec.encode(msg)
        self.write(
            key,
            payload,
            encoding,
            log_time_ns=log_time_ns,
            publish_time_ns=getattr(msg, "stamp_ns", log_time_ns),
            sequence=getattr(msg, "seq", 0) & 0xFFFFFFFF,
        )

    def flush(self) -> None:
        """Close the chunk in progress and push it to disk: a crash after this loses nothing before it."""
        if not self._finished:
            self._writer.flush()

    def finish(self) -> None:
        """Write the summary and close the file; safe to call twice."""
        if self._finished:
            return
        self._finished = True
        self._writer.finish()
        self._stream.close()
