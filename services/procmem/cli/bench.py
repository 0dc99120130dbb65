"""``procmem bench [WHAT] [--json]``: benchmarks that print measured figures (never asserted in tests).

Without WHAT it runs ``pipeline``, the end-to-end figures (throughput, live latency, memory).

Examples::

    procmem bench                   # = procmem bench pipeline
    procmem bench perception --json
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from procmem.cli._family import register_family


def register(sub: Any) -> None:
    parser = register_family(sub, "bench", "run a benchmark and print its figures (default: pipeline)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.set_defaults(func=run_default)


def run_default(args: argparse.Namespace) -> int:
    from procmem.cli import bench_pipeline

    defaults = argparse.Namespace(compose=Path("compose.yaml"), window=8, live_s=300.0, json=args.json)
    return bench_pipeline.run(defaults)
