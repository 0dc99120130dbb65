"""Read procmem MCAP recordings: messages in log-time order, a summary, one-line errors.

A finished file is read through its summary (chunk index, channels, statistics). A file cut
short by a crash has no footer: its data section is scanned record by record instead, and every
chunk that was written completely is read; the incomplete tail is ignored (``truncated`` says
so). Chunks are decompressed one at a time and merged by log time, so memory stays bounded by a
few chunks whatever the file size. Anything else wrong with a file raises ``RecordingError``
with one line naming the file and the byte offset.
"""

from __future__ import annotations

import heapq
import io
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Footer, Header, Message, Schema, Statistics
from mcap.stream_reader import breakup_chunk

from procmem.errors import ConfigError, ProcmemError, RecordingError
from procmem.recording.summary import ChannelSummary, RecordingSummary
from procmem.wire import codec

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")
_FOOTER_LEN = 8 + 8 + 4
_TAIL = _RECORD_HEAD.size + _FOOTER_LEN + len(MAGIC)


@dataclass(frozen=True, slots=True)
class RecordedMessage:
    """One recorded sample: the exact bus bytes and where and when they were seen."""

    key: str
    payload: bytes
    encoding: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    channel_id: int
    """Its channel in ``Recording.channels`` (topic, metadata, schema id), for exact copies."""


@dataclass(frozen=True, slots=True)
class _ChunkRef:
    offset: int
    start_ns: int
    end_ns: int
    channel_ids: frozenset[int] | None
    """Channels with messages in the chunk (from the index), None when unknown."""


class Recording:
    """An opened MCAP file; use ``open_recording``. Iterating ``messages`` re-reads the file."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.channels: dict[int, Channel] = {}
        self.schemas: dict[int, Schema] = {}
        self.truncated = False
        self._fd = -1
        try:
            self._fd = os.open(path, os.O_RDONLY)
        except FileNotFoundError:
            raise RecordingError(f"{path}: no such file") from None
        except OSError as exc:
            raise RecordingError(f"{path}: cannot read: {exc.strerror}") from None
        try:
            self.size = os.fstat(self._fd).st_size
            self.header = self._read_header()
            self._chunks = self._index()
        except BaseException:
            self.close()
            raise

    # -- file access -------------------------------------------------------------------------

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()

    def _read(self, offset: int, length: int) -> bytes:
        if self._fd < 0:
            raise RecordingError(f"{self.path}: recording is closed")
        data = os.pread(self._fd, length, offset)
        if len(data) != length:
            raise RecordingError(f"{self.path}: truncated at byte {offset + len(data)}")
        return data

    def _corrupt(self, offset: int, what: str) -> RecordingError:
        return RecordingError(f"{self.path}: corrupt MCAP file ({what} at byte {offset})")

    def _record(self, offset: int) -> tuple[int, int]:
        """(opcode, body length) of the record at ``offset``."""
        opcode, length = _RECORD_HEAD.unpack(self._read(offset, _RECORD_HEAD.size))
        return opcode, length

    def _parse(self, offset: int, expected: Opcode, parse: Any) -> Any:
        opcode, length = self._record(offset)
        if opcode != expected:
            raise self._corrupt(offset, f"expected a {expected.name} record, found opcode {opcode:#x}")
        body = self._read(offset + _RECORD_HEAD.size, length)
        try:
            return parse(ReadDataStream(io.BytesIO(body)), length)
        except Exception as exc:  # struct/unicode/EOF errors all mean a damaged record
            raise self._corrupt(
                offset, f"unreadable {expected.name} record: {exc or type(exc).__name__}"
            ) from None

    # -- opening -----------------------------------------------------------------------------

    def _read_header(self) -> Header:
        if self.size < len(MAGIC) or os.pread(self._fd, len(MAGIC), 0) != MAGIC:
            raise RecordingError(f"{self.path}: not an MCAP file")
        if self.size < len(MAGIC) + _RECORD_HEAD.size:
            raise RecordingError(f"{self.path}: truncated MCAP file (no header)")
        try:
            header: Header = self._parse(len(MAGIC), Opcode.HEADER, lambda s, n: Header.read(s))
        except RecordingError as exc:
            if "truncated" in str(exc):
                raise RecordingError(f"{self.path}: truncated MCAP file (no header)") from None
            raise
        return header

    def _footer(self) -> Footer | None:
        """The footer, or None when the file does not end with one (cut short)."""
        if self.size < len(MAGIC) + _TAIL or os.pread(self._fd, len(MAGIC), self.size - len(MAGIC)) != MAGIC:
            return None
        offset = self.size - _TAIL
        opcode, length = self._record(offset)
        if opcode != Opcode.FOOTER or length != _FOOTER_LEN:
            return None
        footer: Footer = self._parse(offset, Opcode.FOOTER, lambda s, n: Footer.read(s))
        return footer

    def _index(self) -> list[_ChunkRef]:
        footer = self._footer()
        if footer is None:
            self.truncated = True
            return self._scan()
        if footer.summary_start == 0:
            return self._scan()
        chunks: list[_ChunkRef] = []
        offset, stop = footer.summary_start, self.size - _TAIL
        while offset < stop:
            opcode, length = self._record(offset)
            if opcode == Opcode.SCHEMA:
                schema: Schema = self._parse(offset, Opcode.SCHEMA, lambda s, n: Schema.read(s))
                self.schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                channel: Channel = self._parse(offset, Opcode.CHANNEL, lambda s, n: Channel.read(s))
                self.channels[channel.id] = channel
            elif opcode == Opcode.CHUNK_INDEX:
                ci: ChunkIndex = self._parse(offset, Opcode.CHUNK_INDEX, lambda s, n: ChunkIndex.read(s))
                ids = frozenset(ci.message_index_offsets) or None
                chunks.append(
                    _ChunkRef(ci.chunk_start_offset, ci.message_start_time, ci.message_end_time, ids)
                )
            elif opcode == Opcode.STATISTICS:
                self.statistics: Statistics = self._parse(
                    offset, Opcode.STATISTICS, lambda s, n: Statistics.read(s)
                )
            offset += _RECORD_HEAD.size + length
        return chunks if chunks else self._scan()

    def _scan(self) -> list[_ChunkRef]:
        """Walk the data section; stop at its end or at the first incomplete record."""
        chunks: list[_ChunkRef] = []
        _, length = self._record(len(MAGIC))
        offset = len(MAGIC) + _RECORD_HEAD.size + length
        while offset + _RECORD_HEAD.size <= self.size:
            opcode, length = self._record(offset)
            end = offset + _RECORD_HEAD.size + length
            if end > self.size:
                self.truncated = True
                break
            if opcode in (Opcode.DATA_END, Opcode.FOOTER):
                break
            if opcode == Opcode.CHUNK:
                start_ns, end_ns = struct.unpack("<QQ", self._read(offset + _RECORD_HEAD.size, 16))
                chunks.append(_ChunkRef(offset, start_ns, end_ns, None))
            elif opcode == Opcode.MESSAGE:
                raise RecordingError(f"{self.path}: unchunked MCAP files are not supported")
            offset = end
        else:
            self.truncated = True
        return chunks

    # -- reading -----------------------------------------------------------------------------

    def _chunk_records(self, ref: _ChunkRef) -> tuple[str, list[Any]]:
        """(compression, records) of a chunk; its schemas and channels become known."""
        chunk: Chunk = self._parse(ref.offset, Opcode.CHUNK, lambda s, n: Chunk.read(s))
        try:
            records = breakup_chunk(chunk, validate_crc=True)
        except Exception as exc:  # zstd, lz4, CRC and struct errors: the chunk is damaged
            raise self._corrupt(ref.offset, f"bad chunk: {exc or type(exc).__name__}") from None
        for record in records:
            if isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
        return chunk.compression or "none", records

    def key_of(self, channel: Channel) -> str:
        return channel.metadata.get("zenoh_key", channel.topic)

    @staticmethod
    def is_procmem(channel: Channel) -> bool:
        """A channel of bus traffic (it names its Zenoh key); others are other tools' twins."""
        return "zenoh_key" in channel.metadata

    def encoding_of(self, channel: Channel) -> str:
        return channel.metadata.get("zenoh_encoding", channel.message_encoding)

    def decoded(self, msg: RecordedMessage, cls: type[Any] | None = None) -> Any:
        """The message ``msg`` holds (of type ``cls`` if given); RecordingError naming it if invalid."""
        try:
            return codec.decode(msg.payload, msg.encoding, expected=cls)
        except ProcmemError as exc:
            what = cls.SCHEMA if cls is not None else "procmem message"
            raise RecordingError(
                f"{self.path}: the {msg.key} message logged at {msg.log_time_ns} ns is not a valid {what}: {exc}"
            ) from None

    def _channel(self, record: Message, offset: int) -> Channel:
        channel = self.channels.get(record.channel_id)
        if channel is None:
            raise self._corrupt(offset, f"message on unknown channel {record.channel_id}")
        return channel

    def messages(
        self,
        keys: str | Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[RecordedMessage]:
        """Messages with ``start_ns <= log_time <= end_ns`` on keys matching ``keys``, by log time.

        ``keys`` are Zenoh key expressions (``procmem/default/**``). Ties keep file order. Only
        procmem's own channels are read: twins written for other tools (``is_procmem`` false) are
        not bus traffic, so replay and the commands built on this never see them.
        """
        match = key_matcher(keys)
        lo = start_ns if start_ns is not None else 0
        hi = end_ns if end_ns is not None else 2**64
        wanted = self._wanted_channels(match)
        heap: list[tuple[int, int, int, Any]] = []
        for ref in self._chunks:
            if ref.end_ns < lo or ref.start_ns > hi:
                continue
            if wanted is not None and ref.channel_ids is not None and not ref.channel_ids & wanted:
                continue
            heap.append((ref.start_ns, ref.offset, -1, ref))
        heapq.heapify(heap)
        while heap:
            _, offset, index, item = heapq.heappop(heap)
            if index >= 0:
                yield item
                continue
            for i, record in enumerate(self._chunk_records(item)[1]):
                if not isinstance(record, Message) or not lo <= record.log_time <= hi:
                    continue
                channel = self._channel(record, offset)
                key = self.key_of(channel)
                if self.is_procmem(channel) and match(key):
                    msg = RecordedMessage(
                        key,
                        record.data,
                        self.encoding_of(channel),
                        record.log_time,
                        record.publish_time,
                        record.sequence,
                        channel.id,
                    )
                    heapq.heappush(heap, (record.log_time, offset, i, msg))

    def _wanted_channels(self, match: Any) -> frozenset[int] | None:
        """Channel ids matching the key filter, when the channels are known before reading."""
        if not self.channels:
            return None
        return frozenset(
            cid for cid, ch in self.channels.items() if self.is_procmem(ch) and match(self.key_of(ch))
        )

    @property
    def start_ns(self) -> int | None:
        """Log time of the first message (from the chunk index, without reading chunks)."""
        return min((c.start_ns for c in self._chunks), default=None)

    @property
    def end_ns(self) -> int | None:
        return max((c.end_ns for c in self._chunks), default=None)

    def summary(self) -> RecordingSummary:
        """Channels, counts, bytes, times and schemas; reads (and CRC-checks) every chunk."""
        per: dict[int, ChannelSummary] = {}
        compression: set[str] = set()
        for ref in self._chunks:
            kind, chunk_records = self._chunk_records(ref)
            compression.add(kind)
            for record in chunk_records:
                if not isinstance(record, Message):
                    continue
                channel = self._channel(record, ref.offset)
                cs = per.get(channel.id)
                if cs is None:
                    schema = self.schemas.get(channel.schema_id)
                    name = channel.metadata.get("schema") or (schema.name if schema else "")
                    cs = per[channel.id] = ChannelSummary(
                        self.key_of(channel), self.encoding_of(channel), name
                    )
                cs.count += 1
                cs.bytes += len(record.data)
                cs.first_ns = record.log_time if cs.first_ns is None else min(cs.first_ns, record.log_time)
                cs.last_ns = record.log_time if cs.last_ns is None else max(cs.last_ns, record.log_time)
        for cid, channel in self.channels.items():
            if cid not in per:
                schema = self.schemas.get(channel.schema_id)
                per[cid] = ChannelSummary(
                    self.key_of(channel), self.encoding_of(channel), schema.name if schema else ""
                )
        return RecordingSummary(
            path=self.path,
            size_bytes=self.size,
            profile=self.header.profile,
            library=self.header.library,
            truncated=self.truncated,
            chunk_count=len(self._chunks),
            compression=sorted(compression),
            channels=sorted(per.values(), key=lambda c: c.key),
            schemas=sorted({s.name for s in self.schemas.values()}),
        )


def key_matcher(keys: str | Iterable[str] | None) -> Any:
    """A predicate on keys: does any of the Zenoh key expressions ``keys`` include it?"""
    if keys is None:
        return lambda key: True
    import zenoh

    exprs = [keys] if isinstance(keys, str) else list(keys)
    try:
        compiled = [zenoh.KeyExpr.autocanonize(e) for e in exprs]
    except zenoh.ZError as exc:
        raise ConfigError("key expression", exprs, str(exc).splitlines()[0]) from None

    seen: dict[str, bool] = {}

    def match(key: str) -> bool:
        if key not in seen:
            try:
                k = zenoh.KeyExpr(key)
            except zenoh.ZError:
                seen[key] = False
            else:
                seen[key] = any(e.includes(k) for e in compiled)
        return seen[key]

    return match


def open_recording(path: str | Path) -> Recording:
    """Open and index an MCAP recording; RecordingError (one line) if it cannot be read."""
    p = Path(path)
    if p.is_dir():
        raise RecordingError(f"{p}: is a directory, not an MCAP file")
    return Recording(p)
