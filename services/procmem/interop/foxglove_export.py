"""A procmem recording with Foxglove twins: every original channel byte for byte, plus ``twins``.

The originals keep their channel records (topic, encoding, metadata, JSON Schema) and every
message its payload, log time, publish time and sequence, so the result still replays like its
source; the twin channels carry no ``zenoh_key``, so replay and the other commands skip them.
Twins already in the source (an exported file exported again) are dropped and made anew.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass, field
from pathlib import Path

from procmem.interop.twins import Twin, Twins
from procmem.recording.reader import open_recording
from procmem.recording.writer import RecordingWriter, finished_output
from procmem.wire import keys


@dataclass
class ExportStats:
    """Messages copied and twins written, per topic."""

    copied: int = 0
    twins: collections.Counter[str] = field(default_factory=collections.Counter)


def write_twins(writer: RecordingWriter, twins: list[Twin], stats: ExportStats | None = None) -> None:
    """Append twins, registering their channels on first use."""
    for twin in twins:
        ch = twin.channel
        channel_id = writer.channel(
            ch.topic,
            message_encoding=ch.message_encoding,
            schema_name=ch.schema_name,
            schema_encoding=ch.schema_encoding,
            schema_data=ch.schema_data,
        )
        writer.add(channel_id, twin.payload, log_time_ns=twin.log_time_ns, publish_time_ns=twin.log_time_ns)
        if stats is not None:
            stats.twins[ch.topic] += 1


def export_foxglove(src: str | Path, out: str | Path) -> ExportStats:
    """Write ``src`` with its Foxglove twins to ``out``; returns what it wrote."""
    stats = ExportStats()
    twins = Twins()
    with open_recording(src) as rec, finished_output(out) as writer:
        for m in rec.messages():
            channel = rec.channels[m.channel_id]
            schema = rec.schemas.get(channel.schema_id)
            channel_id = writer.channel(
                channel.topic,
                message_encoding=channel.message_encoding,
                schema_name=schema.name if schema is not None else "",
                schema_encoding=schema.encoding if schema is not None else "",
                schema_data=schema.data if schema is not None else b"",
                metadata=dict(channel.metadata),
            )
            writer.add(
                channel_id,
                m.payload,
                log_time_ns=m.log_time_ns,
                publish_time_ns=m.publish_time_ns,
                sequence=m.sequence,
            )
            stats.copied += 1
            topic = keys.topic_for_key(m.key)
            if topic is not None and twins.wants(topic):
                write_twins(writer, twins.of(m.key, rec.decoded(m, topic.message), m.log_time_ns), stats)
    return stats
