"""``procmem run router``: the embedded Zenoh router every service connects to.

Examples::

    procmem run router                                  # tcp/127.0.0.1:7447
    procmem run router -l tcp/0.0.0.0:7447              # reachable from other hosts
    procmem run router -l tcp/10.0.0.2:7447 -e tcp/10.0.0.1:7447   # and linked to another host's router
    procmem run router -c certs/router.json5 -l tls/127.0.0.1:7447  # mTLS + ACL (procmem certs)

Without ``--listen`` it listens on the ``--connect`` endpoint (so ``-e`` and ``$PROCMEM_CONNECT``
name the same port for the router and its clients); with ``--listen``, ``-e`` names other routers
to link to (several hosts). It holds its liveliness token until stopped.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from procmem.services.service import Service
from procmem.settings import BusConfig


class RouterService(Service):
    """A session in router mode that only holds its token (the default ``produce``)."""

    name = "router"

    @classmethod
    def bus_config(cls, args: argparse.Namespace) -> BusConfig:
        cfg = super().bus_config(args)
        peers = tuple(args.connect or ()) if cfg.listen else ()
        return replace(cfg, mode="router", listen=cfg.listen or cfg.connect, connect=peers)


SERVICE = RouterService
