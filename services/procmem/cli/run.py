"""``procmem run <process> [flags]``: start one process (what compose.yaml calls), every one the same way.

Examples::

    procmem run router                      # the embedded Zenoh router on tcp/127.0.0.1:7447
    procmem run segmentation --namespace lab
    procmem run memory --db memory.sqlite3
    procmem run capture --source sim:water-flower:1
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from procmem.services import PROCESSES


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
    from procmem.bus import run_service
    from procmem.cli._parser import Parser
    from procmem.services import service_class
    from procmem.settings import add_bus_args

    cls = service_class(args.service)
    parser = Parser(
        prog=f"procmem run {args.service}",
        description=sys.modules[cls.__module__].__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    cls.add_arguments(parser)
    add_bus_args(parser)
    return run_service(cls, parser.parse_args(args.service_args))
