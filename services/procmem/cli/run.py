"""``procmem run <service> [flags]``: start one service process (what compose.yaml calls).

Examples::

    procmem run router                      # the embedded Zenoh router on tcp/127.0.0.1:7447
    procmem run segmentation --namespace lab
    procmem run memory --db memory.sqlite3
"""

from __future__ import annotations

import argparse
import importlib
from typing import Any

PROCESSES = ("router", "capture", "segmentation", "recognition", "voting", "memory")


def register(sub: Any) -> None:
    p = sub.add_parser(
        "run",
        help="start one service process",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("service", choices=PROCESSES)
    p.add_argument("service_args", nargs=argparse.REMAINDER, help="the service's own flags (see --help)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    module = importlib.import_module(f"procmem.services.{args.service}")
    return int(module.main(args.service_args))
