"""``procmem bench [WHAT] [--json]``: benchmarks that print measured figures (never asserted in tests).

Without WHAT it runs ``pipeline``, the end-to-end figures (throughput, live latency, memory).

Examples::

    procmem bench                   # = procmem bench pipeline
    procmem bench perception --json
"""

from __future__ import annotations

import argparse
from typing import Any

from procmem.cli._family import register_family


def register(sub: Any) -> None:
    parser = register_family(sub, "bench", "run a benchmark and print its figures (default: pipeline)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.set_defaults(func=run_default)


def run_default(args: argparse.Namespace) -> int:
    """``bench pipeline`` with its own defaults (read from its parser, so they never drift)."""
    from procmem.cli import bench_pipeline

    sub = argparse.ArgumentParser(prog="procmem bench").add_subparsers()
    bench_pipeline.register(sub)
    defaults = sub.choices["pipeline"].parse_args(["--json"] if args.json else [])
    return bench_pipeline.run(defaults)
