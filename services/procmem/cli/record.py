"""``procmem record -o FILE.mcap``: record bus traffic to MCAP (like ``ros2 bag record``).

One channel per Zenoh key with the exact msgpack bytes, the JSON Schema embedded, zstd chunks,
an index and a summary. ``--foxglove`` also writes the Foxglove twins of what it records, as
``procmem export foxglove`` would (docs/foxglove.md). Ctrl-C (SIGINT) or SIGTERM finishes the file; a recorder killed outright
leaves a file readable up to its last flush (every 0.5 s).

Examples::

    procmem record -o demo.mcap                        # everything under procmem/default/
    procmem record -o frames.mcap --keys frame --keys 'demo/**' --duration 10
    procmem record -o lab.mcap --namespace lab -e tcp/10.0.0.5:7447
    procmem record -o acks.mcap --keys 'procmem/*/ack/**'    # absolute expressions work too
    procmem record -o session.mcap --foxglove           # with Foxglove twins (procmem[foxglove])
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    from procmem.settings import add_bus_args

    p = sub.add_parser(
        "record",
        help="record bus traffic to an MCAP file",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE.mcap", help="file to write")
    p.add_argument(
        "--keys",
        action="append",
        metavar="EXPR",
        help="Zenoh key expression, relative to procmem/<ns>/ unless it starts with procmem/ "
        "(repeatable; default: everything except ack/**)",
    )
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument(
        "--foxglove", action="store_true", help="also write Foxglove twin channels (needs procmem[foxglove])"
    )
    add_bus_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from procmem.bus import Bus, bus_config_from_args, stop_on_signals
    from procmem.cli._paths import output_file
    from procmem.errors import ConfigError
    from procmem.recording.recorder import record

    if args.duration is not None and args.duration <= 0:
        raise ConfigError("--duration", args.duration, "must be > 0")
    output_file(args.output, "-o")
    also = None
    if args.foxglove:
        from procmem.interop.foxglove_export import TwinWriter

        also = TwinWriter()
    stop = stop_on_signals()
    with Bus(bus_config_from_args(args), "record") as bus:
        stats = record(bus, args.output, stop, key_exprs=args.keys, duration_s=args.duration, also=also)
    mb = sum(stats.bytes.values()) / 1e6
    print(
        f"recorded {stats.messages} messages ({mb:.2f} MB) on {len(stats.counts)} keys in {stats.seconds:.1f} s"
    )
    for key in sorted(stats.counts):
        print(f"  {key}: {stats.counts[key]} messages, {stats.bytes[key] / 1e6:.2f} MB")
    for key in sorted(stats.skipped):
        print(f"  skipped {key}: {stats.skipped[key]} samples (not a procmem message, or an ack)")
    if also is not None:
        print(f"  Foxglove twins: {sum(also.written.values())} on {len(also.written)} topics")
    for key in sorted(stats.no_twins):
        print(f"  no twins for {stats.no_twins[key]} messages on {key} (they do not decode)")
    print(f"wrote {args.output}")
    return 0
