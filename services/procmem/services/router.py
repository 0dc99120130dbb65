"""``procmem run router``: the embedded Zenoh router every service connects to.

Examples::

    procmem run router                                  # tcp/127.0.0.1:7447
    procmem run router -l tcp/0.0.0.0:7447              # reachable from other hosts
    procmem run router -l tcp/10.0.0.2:7447 -e tcp/10.0.0.1:7447   # and linked to another host's router
    procmem run router -c certs/router.json5 -l tls/127.0.0.1:7447  # mTLS + ACL (procmem certs)
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
from dataclasses import replace

from procmem import bus
from procmem.errors import ProcmemError

log = logging.getLogger(__name__)


def run(cfg: bus.BusConfig, stop: threading.Event) -> None:
    """Hold a router session (and its liveliness token) until ``stop`` is set."""
    with bus.Bus(cfg, "router") as b:
        b.alive()
        log.info("router: listening on %s", ", ".join(cfg.listen))
        while not stop.wait(0.5):
            pass


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="procmem run router", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    bus.add_bus_args(parser)
    args = parser.parse_args(argv)
    cfg = bus.bus_config_from_args(args)
    # With --listen, -e names other routers to link to (several hosts); without, where to listen.
    peers = tuple(args.connect or ()) if cfg.listen else ()
    cfg = replace(cfg, mode="router", listen=cfg.listen or cfg.connect, connect=peers)
    stop = bus.stop_on_signals()
    try:
        run(cfg, stop)
    except ProcmemError as exc:
        print(f"procmem: error: {exc}", file=sys.stderr)
        return 1
    return 0
