"""``procmem view``: watch a running pipeline in Foxglove (a live Foxglove WebSocket server).

Subscribes to the namespace's frames, hypotheses, observations, marks, executions, recognised
tasks and learned procedures and serves their Foxglove twins (the same channels as ``procmem
export foxglove``) on ``ws://HOST:PORT``. In the Foxglove app: *Open connection*, *Foxglove
WebSocket*, that URL; then import docs/foxglove-layout.json. Needs ``procmem[foxglove]``.
Ctrl-C or SIGTERM stops it.

Examples::

    procmem view                                   # ws://127.0.0.1:8765, bus tcp/127.0.0.1:7447
    procmem view --port 8766 --namespace lab
    procmem view --host 0.0.0.0 -e tcp/10.0.0.5:7447    # serve other machines (no TLS, no auth)
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    from procmem.settings import add_bus_args

    p = sub.add_parser(
        "view",
        help="serve the pipeline live to Foxglove (WebSocket)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--port", type=int, default=8765, help="WebSocket port (default 8765, Foxglove's; 0 = any free)"
    )
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    add_bus_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import cv2

    from procmem.bus import bus_config_from_args, stop_on_signals
    from procmem.errors import ConfigError
    from procmem.interop.view import Server, view

    if not 0 <= args.port <= 65535:
        raise ConfigError("--port", args.port, "must be 0-65535")
    cv2.setNumThreads(1)  # a long-running process beside the pipeline's, on shared cores
    cfg = bus_config_from_args(args)
    stop = stop_on_signals()

    def ready(server: Server) -> None:
        print(f"serving namespace {cfg.namespace} to Foxglove on ws://{args.host}:{server.port}", flush=True)
        print(f"open {server.url()}", flush=True)

    stats = view(cfg, stop, host=args.host, port=args.port, ready=ready)
    print(
        f"received {stats.received} messages, sent {stats.sent} twins; "
        f"{stats.dropped_frames} stale frames dropped, {stats.rejected} messages rejected"
    )
    return 0
