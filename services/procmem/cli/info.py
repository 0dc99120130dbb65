"""``procmem info FILE.mcap``: what a recording holds (like ``ros2 bag info``).

Reads every chunk, so a damaged file is found here: a corrupt, truncated or non-MCAP file gives
one line and exit code 1.

Examples::

    procmem info recordings/train/water-flower-1.mcap
    procmem info demo.mcap other.mcap
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "info",
        help="describe an MCAP recording",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("files", nargs="+", metavar="FILE.mcap")
    p.set_defaults(func=run)


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return ""


def _when(ns: int | None) -> str:
    import datetime

    if ns is None:
        return "-"
    t = datetime.datetime.fromtimestamp(ns / 1e9, tz=datetime.UTC)
    return f"{t:%b %d %Y %H:%M:%S}.{t.microsecond // 1000:03d} UTC ({ns / 1e9:.9f})"


def run(args: argparse.Namespace) -> int:
    from procmem.errors import RecordingError
    from procmem.recording.reader import open_recording

    for i, path in enumerate(args.files):
        with open_recording(path) as rec:
            s = rec.summary()
        if s.truncated:
            raise RecordingError(
                f"{path}: truncated MCAP file (no footer: its recorder did not finish); "
                f"{s.chunk_count} complete chunks hold {s.message_count} messages "
                f"({s.duration_ns / 1e9:.3f} s), replayable with --allow-truncated"
            )
        if i:
            print()
        print(f"Files:             {path}")
        print(f"Bag size:          {_size(s.size_bytes)}")
        print(f"Storage id:        mcap (profile {s.profile or '-'}, library {s.library or '-'})")
        print(f"Duration:          {s.duration_ns / 1e9:.3f}s")
        print(f"Start:             {_when(s.start_ns)}")
        print(f"End:               {_when(s.end_ns)}")
        print(f"Messages:          {s.message_count}")
        print(f"Compression:       {', '.join(s.compression) or 'none'} ({s.chunk_count} chunks)")
        print(f"Schemas:           {', '.join(s.schemas) or '-'}")
        width = max((len(c.key) for c in s.channels), default=0)
        for j, c in enumerate(s.channels):
            head = "Topic information: " if j == 0 else " " * 19
            print(
                f"{head}{c.key:<{width}} | Schema: {c.schema or '-'} | Count: {c.count} | "
                f"Rate: {c.rate_hz:.2f} Hz | Size: {_size(c.bytes)} | Encoding: {c.encoding}"
            )
    return 0
