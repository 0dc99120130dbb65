"""An MCAP writer that always finishes its file: one channel per Zenoh key, verbatim bus bytes.

Each channel has message encoding ``msgpack``, the message's JSON Schema as its schema
(encoding ``jsonschema``), and metadata ``zenoh_key``, ``zenoh_encoding`` and ``schema``
(``Name/major``). Chunks are indexed and zstd-compressed by default (``compression``: ``lz4`` or
``none`` for files made for replay speed: no decompression when they are read); the summary is
written on ``finish``.
Other tools' channels (Foxglove twins, ROS 2 topics) go through ``channel``: they carry no
``zenoh_key``, which is how readers tell them from procmem's own.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from procmem.errors import RecordingError
from procmem.wire import codec, messages, schema

PROFILE = "procmem"
CHUNK_SIZE = 4 * 1024 * 1024
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
"""Chunk compression by name (MCAP's own names)."""


class RecordingWriter:
    """Context manager around ``mcap.writer.Writer``; channels and schemas are registered lazily."""

    def __init__(
        self,
        path: str | Path,
        *,
        chunk_size: int = CHUNK_SIZE,
        profile: str = PROFILE,
        compression: str = "zstd",
    ) -> None:
        self.path = Path(path)
        if compression not in COMPRESSIONS:
            raise ValueError(f"unknown chunk compression {compression!r} (use {', '.join(COMPRESSIONS)})")
        try:
            self._stream: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in finish()
        except OSError as exc:
            raise RecordingError(f"cannot write {self.path}: {exc.strerror}") from None
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=COMPRESSIONS[compression])
        self._writer.start(profile=profile, library="procmem")
        self._channels: dict[str, tuple[int, str]] = {}
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._encodings: dict[str, str] = {}
        self._finished = False

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.finish()

    def channel(
        self,
        topic: str,
        *,
        message_encoding: str,
        schema_name: str,
        schema_encoding: str,
        schema_data: bytes,
        metadata: dict[str, str] | None = None,
    ) -> int:
        """The id of ``topic``'s channel, registering it (and its schema, once) on first use.

        An empty ``schema_name`` means a schemaless channel (schema id 0).
        """
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != message_encoding:
                raise RecordingError(f"{topic}: encoding changed from {known[1]} to {message_encoding}")
            return known[0]
        ref = (schema_name, schema_encoding, schema_data)
        if not schema_name:
            self._schemas[ref] = 0
        elif ref not in self._schemas:
            self._schemas[ref] = self._writer.register_schema(
                name=schema_name, encoding=schema_encoding, data=schema_data
            )
        channel_id = self._writer.register_channel(
            topic=topic,
            message_encoding=message_encoding,
            schema_id=self._schemas[ref],
            metadata=metadata or {},
        )
        self._channels[topic] = (channel_id, message_encoding)
        return channel_id

    def _procmem_channel(self, key: str, encoding: str) -> int:
        known = self._encodings.get(key)
        if known is not None:
            if known != encoding:
                raise RecordingError(f"{key}: encoding changed from {known} to {encoding}")
            return self._channels[key][0]
        name, major = codec.parse_encoding(encoding)
        cls = messages.BY_SCHEMA.get(name)
        if cls is None:
            raise RecordingError(f"{key}: unknown message type {name}")
        ref = f"{name}/{major}"
        self._encodings[key] = encoding
        return self.channel(
            key,
            message_encoding="msgpack",
            schema_name=ref,
            schema_encoding="jsonschema",
            schema_data=schema.schema_text(cls).encode(),
            metadata={"zenoh_key": key, "zenoh_encoding": encoding, "schema": ref},
        )

    def add(
        self, channel_id: int, payload: bytes, *, log_time_ns: int, publish_time_ns: int, sequence: int = 0
    ) -> None:
        """Append one message to a channel from ``channel``."""
        self._writer.add_message(
            channel_id, log_time=log_time_ns, data=payload, publish_time=publish_time_ns, sequence=sequence
        )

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
        channel_id = self._procmem_channel(key, encoding)
        self.add(
            channel_id, payload, log_time_ns=log_time_ns, publish_time_ns=publish_time_ns, sequence=sequence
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


@contextlib.contextmanager
def finished_output(path: str | Path, **options: Any) -> Iterator[RecordingWriter]:
    """A writer whose file appears under ``path`` only once it is complete.

    It writes ``.NAME.partial`` beside ``path`` and renames it on success; on any error the partial
    file is removed, so a failed export or import never leaves a half file under the real name.
    """
    out = Path(path)
    tmp = out.with_name(f".{out.name}.partial")
    try:
        with RecordingWriter(tmp, **options) as writer:
            yield writer
        tmp.replace(out)
    except OSError as exc:
        raise RecordingError(f"cannot write {out}: {exc.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)
