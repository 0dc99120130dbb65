"""``procmem bench soak``: the pipeline for M minutes under a seeded chaos schedule.

Examples::

    procmem bench soak --minutes 30
    procmem bench soak --minutes 2 --seed 7 --mean-gap-s 10 --json

Starts compose.yaml's services as ``procmem up`` does (its own router port and a fresh memory),
loops the training recordings through them in lockstep, and SIGKILLs a random one of
segmentation, recognition, voting, memory and the router every ``--mean-gap-s`` seconds on average
(exponential gaps, ``--seed``). Prints frames in and out, drops by reason, kills and restarts, and
whether the memory's procedures equal what the same recordings teach the services in one process.
Exit status 1 if they do not, or if the replay failed.
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "soak",
        help="the pipeline for minutes under seeded SIGKILLs of services and the router",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--minutes", type=float, default=5.0, help="how long to run (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the chaos schedule (default 0)")
    p.add_argument("--mean-gap-s", type=float, default=30.0, help="mean seconds between kills (default 30)")
    p.add_argument("--window", type=int, default=8, help="lockstep window (default 8)")
    p.add_argument(
        "--recordings", default="recordings", help="folder with train/*.mcap (default ./recordings)"
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import json
    import sys
    import tempfile
    from pathlib import Path

    from procmem.errors import ConfigError
    from procmem.settings import free_port
    from procmem.workflows.demo import find_recordings, pipeline_env
    from procmem.workflows.soak import soak

    if not args.minutes > 0 or not args.mean_gap_s > 0:
        raise ConfigError("--minutes/--mean-gap-s", (args.minutes, args.mean_gap_s), "must be > 0")
    train, _ = find_recordings(Path(args.recordings))
    compose = Path("compose.yaml")
    if not compose.is_file():
        raise ConfigError("compose.yaml", str(compose.resolve()), "run from the repository root")
    port = free_port()
    with tempfile.TemporaryDirectory() as tmp:
        env = pipeline_env(port, Path(tmp) / "memory.sqlite3")
        progress = (
            (lambda line: None) if args.json else (lambda line: print(line, file=sys.stderr, flush=True))
        )
        report = soak(
            train,
            args.minutes,
            args.seed,
            compose=compose,
            env=env,
            port=port,
            window=args.window,
            mean_gap_s=args.mean_gap_s,
            progress=progress,
        )
    if args.json:
        print(json.dumps({**dataclasses.asdict(report), "equal": report.equal}, indent=1))
    else:
        print("\n".join(report.lines()))
    return 0 if report.equal and report.error is None else 1
