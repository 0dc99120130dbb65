"""``procmem health SERVICE``: exit 0 if the service's liveliness token is visible, else 1.

It asks (a liveliness get) until the token is seen or ``--timeout`` seconds have passed. A healthy
service that acknowledges messages also gets its last Ack asked for, and the line says what it
dropped in its current stream (``dropped none``, or counts by reason), since a token carries no payload.

It is compose.yaml's healthcheck (``["CMD", "procmem", "health", "memory"]``) and what
``procmem up`` evaluates natively, so Docker and local runs agree on what "healthy" means.

Examples::

    procmem health router
    procmem health memory --namespace lab --timeout 5
    procmem health capture -e tcp/robot.local:7447
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from procmem.wire.messages import Ack

RETRY_S = 0.1
ACK_QUERY_S = 1.0
"""How long a healthy service's last Ack is waited for (a monitor identity may not ask for it)."""


def register(sub: Any) -> None:
    from procmem.settings import add_bus_args

    p = sub.add_parser(
        "health",
        help="is a service alive on the bus (its liveliness token)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("service", help="a procmem program name, e.g. router or memory")
    p.add_argument("--timeout", type=float, default=2.0, metavar="S", help="seconds to wait (default 2)")
    add_bus_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time
    from dataclasses import replace

    from procmem.bus import Bus, bus_config_from_args
    from procmem.errors import TransportError
    from procmem.wire import keys
    from procmem.wire.messages import Ack

    cfg = bus_config_from_args(args)
    cfg = replace(cfg, connect_timeout_ms=max(1, int(args.timeout * 1000)))
    key = keys.alive_key(cfg.namespace, args.service)
    deadline = time.monotonic() + args.timeout
    try:
        with Bus(cfg, "health") as bus:
            # A fresh session can miss a token for a moment (zenoh#2071): ask until the deadline.
            while not (alive := args.service in bus.alive_services(timeout_s=max(0.1, args.timeout))):
                if time.monotonic() + RETRY_S > deadline:
                    break
                time.sleep(RETRY_S)
            replies = (
                bus.query(keys.ack_key(cfg.namespace, args.service), timeout_s=ACK_QUERY_S) if alive else []
            )
    except TransportError as exc:
        print(f"{args.service}: unhealthy ({exc})")
        return 1
    if not alive:
        print(f"{args.service}: unhealthy ({key} not seen)")
        return 1
    last = next((a for a in replies if isinstance(a, Ack)), None)  # none: takes no input, or none yet
    print(f"{args.service}: healthy ({key} seen){f'; {progress(last)}' if last is not None else ''}")
    return 0


def progress(ack: Ack) -> str:
    """An Ack in words: where the service is in which stream, and what it dropped there."""
    dropped = ", ".join(f"{reason} {n}" for reason, n in sorted(ack.dropped.items())) or "none"
    stream = f"stream {ack.stream}, " if ack.stream is not None else ""
    return f"last ack: {stream}frame {ack.frame_seq}, dropped {dropped}"
