"""Settings from flags and the environment: the one place procmem reads ``os.environ``.

Precedence everywhere: the flag, then the variable, then the default. Zenoh is not imported here,
so ``procmem --help`` stays fast; ``procmem.bus`` re-exports the bus part.

=====================  ==================================================  ======================
variable               setting                                             default
=====================  ==================================================  ======================
``PROCMEM_CONNECT``    endpoints to connect to, comma-separated (``-e``)   ``tcp/127.0.0.1:7447``
``PROCMEM_MODE``       Zenoh session mode (``--mode``)                     ``client``
``PROCMEM_NAMESPACE``  key namespace (``-n``)                              ``default``
``PROCMEM_QOS``        ``live`` or ``deterministic`` (``--qos``)           ``deterministic``;
                                                                           capture: ``live``
``PROCMEM_LOG``        logging level (``--log-level``)                     ``info``
=====================  ==================================================  ======================
"""

from __future__ import annotations

import argparse
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import cast

from procmem.errors import ConfigError
from procmem.wire import keys
from procmem.wire.keys import QosMode

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
CONNECT_ENV = "PROCMEM_CONNECT"
MODE_ENV = "PROCMEM_MODE"
NAMESPACE_ENV = "PROCMEM_NAMESPACE"
QOS_ENV = "PROCMEM_QOS"
LOG_ENV = "PROCMEM_LOG"
MODES = ("client", "peer", "router")
QOS_MODES: tuple[QosMode, ...] = ("live", "deterministic")
_NAMESPACE = re.compile(r"^[A-Za-z0-9_\-]+$")


def environment() -> dict[str, str]:
    """A copy of this process's environment: what child processes and compose interpolation start from."""
    return dict(os.environ)


def _env(name: str, env: Mapping[str, str] | None) -> str | None:
    return (os.environ if env is None else env).get(name) or None


def namespace(flag: str | None = None, env: Mapping[str, str] | None = None) -> str:
    """The key namespace: ``flag``, then ``$PROCMEM_NAMESPACE``, then ``default``; checked."""
    value = flag or _env(NAMESPACE_ENV, env) or keys.DEFAULT_NAMESPACE
    if not _NAMESPACE.match(value):
        raise ConfigError("namespace", value, "use letters, digits, '_' and '-' only")
    return value


def connect(flags: list[str] | None = None, env: Mapping[str, str] | None = None) -> tuple[str, ...]:
    """Endpoints to connect to: the ``-e`` flags, then ``$PROCMEM_CONNECT``, then the default."""
    return tuple(flags or (_env(CONNECT_ENV, env) or DEFAULT_ENDPOINT).split(","))


def log_level(env: Mapping[str, str] | None = None) -> str:
    """The default of ``--log-level``: ``$PROCMEM_LOG`` or ``info``."""
    return _env(LOG_ENV, env) or "info"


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
        choices=MODES,
        default=None,
        help=f"Zenoh session mode (default ${MODE_ENV} or client; see docs/bus.md)",
    )
    g.add_argument(
        "-e",
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"endpoint to connect to (default ${CONNECT_ENV} or {DEFAULT_ENDPOINT})",
    )
    g.add_argument("-l", "--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on")
    g.add_argument("-c", "--zenoh-config", metavar="FILE", help="a Zenoh JSON5 config file, applied first")
    g.add_argument("--namespace", "-n", help=f"key namespace (default ${NAMESPACE_ENV} or 'default')")
    g.add_argument(
        "--qos",
        choices=QOS_MODES,
        default=None,
        help="live: camera frames latest-only; deterministic (default): lossless everywhere",
    )


def bus_config_from_args(
    args: argparse.Namespace, *, qos: QosMode = "deterministic", env: Mapping[str, str] | None = None
) -> BusConfig:
    """Resolve the shared flags (flag, then environment, then default; ``qos`` is that default)."""
    qos_value = args.qos or _env(QOS_ENV, env) or qos
    if qos_value not in QOS_MODES:
        raise ConfigError(QOS_ENV, qos_value, "use live or deterministic")
    mode = args.mode or _env(MODE_ENV, env) or "client"
    if mode not in MODES:
        raise ConfigError(MODE_ENV, mode, "use client, peer or router")
    return BusConfig(
        mode=mode,
        connect=connect(args.connect, env),
        listen=tuple(args.listen or ()),
        config_file=args.zenoh_config,
        namespace=namespace(args.namespace, env),
        qos=cast(QosMode, qos_value),
    )


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now (for programs that start their own router)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
