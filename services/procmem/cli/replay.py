"""``procmem replay FILE.mcap [FILE ...]``: publish recordings on the bus (like ``ros2 bag play``).

Keys ``procmem/<recorded-ns>/<suffix>`` are published as ``procmem/<--namespace>/<suffix>``, byte
for byte. ``--lockstep`` replays deterministically and losslessly: frame n+W goes out only after
the pipeline's most downstream alive service (memory, voting, recognition or segmentation) has
acknowledged frame n; each file is drained before the next.

Examples::

    procmem replay recordings/train/water-flower-1.mcap              # recorded timing
    procmem replay demo.mcap --rate 0 --keys frame --keys 'demo/**'   # as fast as possible
    procmem replay demo.mcap --rate 2 --start 5 --end 20 --loop
    procmem replay demo.mcap --namespace lab --remap frame=camera2/frame
    procmem replay recordings/train/*.mcap --lockstep --window 4     # deterministic pipeline run
    procmem replay crashed.mcap --allow-truncated                    # what a killed recorder left
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    from procmem.settings import add_bus_args

    p = sub.add_parser(
        "replay",
        help="publish MCAP recordings on the bus",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("files", nargs="+", metavar="FILE.mcap", help="recordings, played one after another")
    p.add_argument("--rate", type=float, default=1.0, help="1.0 = recorded timing, 0 = as fast as possible")
    p.add_argument("--loop", action="store_true", help="start again after the last file, until Ctrl-C")
    p.add_argument("--start", type=float, metavar="S", help="skip the first S seconds of each file")
    p.add_argument("--end", type=float, metavar="S", help="stop at S seconds from each file's start")
    p.add_argument(
        "--keys",
        action="append",
        default=[],
        metavar="EXPR",
        help="only recorded keys matching EXPR (relative to procmem/<any-ns>/; repeatable)",
    )
    p.add_argument(
        "--remap", action="append", default=[], metavar="FROM=TO", help="rename a key prefix (repeatable)"
    )
    p.add_argument("--lockstep", action="store_true", help="deterministic, lossless, flow-controlled by acks")
    p.add_argument(
        "--window", type=int, default=1, metavar="W", help="lockstep: frames in flight (default 1)"
    )
    p.add_argument("--ack-from", metavar="SERVICE", help="lockstep: the service whose acks gate the replay")
    p.add_argument(
        "--stall-timeout",
        type=float,
        default=60.0,
        metavar="S",
        help="lockstep: fail after S seconds without an ack (deadlock guard, default 60)",
    )
    p.add_argument("--allow-truncated", action="store_true", help="replay the complete chunks of a cut file")
    add_bus_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from procmem.bus import Bus, bus_config_from_args, stop_on_signals
    from procmem.recording.replay import ReplayOptions, open_all, parse_remap, replay

    options = ReplayOptions(
        rate=args.rate,
        loop=args.loop,
        start_s=args.start,
        end_s=args.end,
        keys=tuple(args.keys),
        remap=tuple(parse_remap(r) for r in args.remap),
        lockstep=args.lockstep,
        window=args.window,
        ack_from=args.ack_from,
        stall_timeout_s=args.stall_timeout,
        allow_truncated=args.allow_truncated,
    )
    options.check()
    recordings = open_all(args.files, args.allow_truncated)  # bad files fail before connecting
    cfg = bus_config_from_args(args)
    if args.lockstep:
        cfg = dataclasses.replace(cfg, qos="deterministic")
    stop = stop_on_signals()
    with Bus(cfg, "replay") as bus:
        stats = replay(bus, recordings, options, stop)
    rate = stats.messages / stats.seconds if stats.seconds > 0 else 0.0
    gated = f", lockstep on {stats.terminal} (W={args.window})" if stats.terminal else ""
    print(
        f"replayed {stats.messages} messages ({stats.bytes / 1e6:.2f} MB; {stats.frames} frames, "
        f"{stats.controls} marks) in {stats.seconds:.2f} s ({rate:.0f} msg/s){gated}"
    )
    return 0
