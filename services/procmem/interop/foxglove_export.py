"""A procmem recording with Foxglove twins: every original channel byte for byte, plus ``twins``.

The originals keep their channel records (topic, encoding, metadata, JSON Schema) and every
message its payload, log time, publish time and sequence, so the result still replays like its
source; the twin channels carry no ``zenoh_key``, so replay and the other commands skip them.
Twins already in the source (an exported file exported again) are dropped and made anew.
"""

from __future__ import annotations

import collections
from pathlib import Path

from procmem.errors import SchemaError
from procmem.interop.twins import Twins
from procmem.recording.reader import open_recording
from procmem.recording.writer import RecordingWriter, finished_output
from procmem.wire import codec, keys


class TwinWriter:
    """Writes the twins of each procmem message it is given: for ``export`` and ``record --foxglove``.

    Only messages of the topics that have twins are decoded; a payload that does not decode
    raises the codec's SchemaError (the caller decides: export stops, the recorder counts it).
    """

    def __init__(self) -> None:
        self.twins = Twins()
        self.written: collections.Counter[str] = collections.Counter()

    def __call__(
        self, writer: RecordingWriter, key: str, payload: bytes, encoding: str, log_time_ns: int
    ) -> None:
        topic = keys.topic_for_key(key)
        if topic is None or not self.twins.wants(topic):
            return
        msg = codec.decode(payload, encoding, expected=topic.message)
        for twin in self.twins.of(key, msg, log_time_ns):
            ch = twin.channel
            channel_id = writer.channel(
                ch.topic,
                message_encoding=ch.message_encoding,
                schema_name=ch.schema_name,
                schema_encoding=ch.schema_encoding,
                schema_data=ch.schema_data,
            )
            writer.add(
                channel_id, twin.payload, log_time_ns=twin.log_time_ns, publish_time_ns=twin.log_time_ns
            )
            self.written[ch.topic] += 1


def export_foxglove(src: str | Path, out: str | Path) -> collections.Counter[str]:
    """Write ``src`` with its Foxglove twins to ``out``; returns the twins written per topic.

    Two passes: the originals first, then the twins, so that each chunk holds consecutive frames
    of one kind. Interleaved, a frame's previous one of the same kind lies beyond zstd's match
    window and the file came out 2x larger than the two kinds written apart (docs/foxglove.md).
    MCAP readers order by log time through the index, so file order does not matter to them.
    """
    twin = TwinWriter()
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
        writer.flush()  # the twins start a chunk of their own
        for m in rec.messages():
            try:
                twin(writer, m.key, m.payload, m.encoding, m.log_time_ns)
            except SchemaError:
                rec.decoded(m)  # raises the one-line RecordingError naming the message
    return twin.written
