"""How to reach the bus, without importing zenoh (so ``procmem --help`` stays fast).

``procmem.bus`` re-exports everything here; services import it from there.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

from procmem.errors import ConfigError
from procmem.wire import keys
from procmem.wire.keys import QosMode

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


@dataclass(frozen=True, slots=True)
class BusConfig:
    """How to reach the bus: Zenoh mode and endpoints, namespace, QoS mode."""

    mode: str = "client"
    connect: tuple[str, ...] = (DEFAULT_ENDPOINT,)
    listen: tuple[str, ...] = ()
    config_file: str | None = None
    namespace: str = keys.DEFAULT_NAMESPACE
    qos: QosMode = "deterministic"
    connect_timeout_ms: int = 10_000


def add_bus_args(parser: argparse.ArgumentParser) -> None:
    """The transport flags every procmem program shares (as zenoh-python's examples do)."""
    g = parser.add_argument_group("bus")
    g.add_argument(
        "--mode",
        choices=("client", "peer", "router"),
        default=None,
        help="Zenoh session mode (default $PROCMEM_MODE or client; see docs/bus.md)",
    )
    g.add_argument(
        "-e",
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"endpoint to connect to (default {DEFAULT_ENDPOINT})",
    )
    g.add_argument("-l", "--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on")
    g.add_argument("-c", "--zenoh-config", metavar="FILE", help="a Zenoh JSON5 config file, applied first")
    g.add_argument("--namespace", "-n", help="key namespace (default $PROCMEM_NAMESPACE or 'default')")
    g.add_argument(
        "--qos",
        choices=("live", "deterministic"),
        default=None,
        help="live: camera frames latest-only; deterministic (default): lossless everywhere",
    )


def bus_config_from_args(args: argparse.Namespace) -> BusConfig:
    """Resolve the shared flags (flag, then environment, then default)."""
    qos = args.qos or os.environ.get("PROCMEM_QOS") or "deterministic"
    if qos not in ("live", "deterministic"):
        raise ConfigError("PROCMEM_QOS", qos, "use live or deterministic")
    mode = args.mode or os.environ.get("PROCMEM_MODE") or "client"
    if mode not in ("client", "peer", "router"):
        raise ConfigError("PROCMEM_MODE", mode, "use client, peer or router")
    connect = tuple(args.connect or os.environ.get("PROCMEM_CONNECT", DEFAULT_ENDPOINT).split(","))
    return BusConfig(
        mode=mode,
        connect=connect,
        listen=tuple(args.listen or ()),
        config_file=args.zenoh_config,
        namespace=keys.resolve_namespace(args.namespace),
        qos=qos,  # type: ignore[arg-type]
    )


__all__ = ["DEFAULT_ENDPOINT", "BusConfig", "add_bus_args", "bus_config_from_args", "free_port"]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now (for programs that start their own router)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
