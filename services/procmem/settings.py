"""Settings from flags and the environment: the one place procmem reads ``os.environ``.

Precedence everywhere: the flag, then the variable, then the default. Zenoh is not imported here,
so ``procmem --help`` stays fast; ``procmem.bus`` re-exports the bus part.

=====================  ==================================================  ======================
variable               setting                                             default
=====================  ==================================================  ======================
``PROCMEM_CONNECT``    endpoints to connect to, comma-separated (``-e``)   ``tcp/127.0.0.1:7447``
``PROCMEM_PORT``       the router's port on 127.0.0.1, when no endpoint    ``7447``
                       is given (what ``procmem up`` moves the router to)
``PROCMEM_MODE``       Zenoh session mode (``--mode``)                     ``client``
``PROCMEM_NAMESPACE``  key namespace (``-n``)                              ``default``
``PROCMEM_QOS``        ``live`` or ``deterministic`` (``--qos``)           ``deterministic``;
                                                                           capture: ``live``
``PROCMEM_LOG``        logging level (``--log-level``)                     ``info``
``PROCMEM_SECURE``     a ``procmem certs`` folder: mTLS (``--secure``)     none
``PROCMEM_IDENTITY``   whose certificate, with ``--secure`` (``--identity``)  the program's own
``PROCMEM_ZENOH_CONFIG``  a Zenoh JSON5 config file (``-c``)               none
``PROCMEM_MODEL``      recognition's perception model (``--model``)        the bundled model
``PROCMEM_SKIN``       segmentation's skin detector (``--skin``):           ``rule``
                       ``rule``, ``histogram`` or a skin model file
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
DEFAULT_SECURE_ENDPOINT = "tls/127.0.0.1:7447"
SECURE_PROTOCOLS = ("tls/", "quic/")
"""The link protocols a secured router listens on (both TLS underneath)."""
CONNECT_ENV = "PROCMEM_CONNECT"
PORT_ENV = "PROCMEM_PORT"
MODE_ENV = "PROCMEM_MODE"
NAMESPACE_ENV = "PROCMEM_NAMESPACE"
QOS_ENV = "PROCMEM_QOS"
LOG_ENV = "PROCMEM_LOG"
SECURE_ENV = "PROCMEM_SECURE"
IDENTITY_ENV = "PROCMEM_IDENTITY"
ZENOH_CONFIG_ENV = "PROCMEM_ZENOH_CONFIG"
MODEL_ENV = "PROCMEM_MODEL"
SKIN_ENV = "PROCMEM_SKIN"
SKIN_NAMES = ("rule", "histogram")
"""The skin detectors named rather than given as a file (``--skin``, ``$PROCMEM_SKIN``)."""
REPLICA_ENV = "PROCMEM_REPLICA"
SOURCE_ENV = "PROCMEM_SOURCE"
"""compose.yaml's capture source (``procmem up --camera NS=SOURCE`` sets it per camera)."""
DB_ENV = "PROCMEM_DB"
"""compose.yaml's memory database of a local run (one per camera with ``procmem up --cameras``)."""
MEMORY_DB = "procmem-memory.sqlite3"
"""The memory database when neither ``--db`` nor ``$PROCMEM_DB`` names one."""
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


def connect(
    flags: list[str] | None = None, env: Mapping[str, str] | None = None, *, secure: bool = False
) -> tuple[str, ...]:
    """Endpoints to connect to: the ``-e`` flags, then ``$PROCMEM_CONNECT``, then the router on
    127.0.0.1 at ``$PROCMEM_PORT``, then the default (``tls/`` on a secured bus)."""
    if flags:
        return tuple(flags)
    endpoints = _env(CONNECT_ENV, env)
    if endpoints:
        return tuple(endpoints.split(","))
    default = DEFAULT_SECURE_ENDPOINT if secure else DEFAULT_ENDPOINT
    port = _env(PORT_ENV, env)
    if port is None:
        return (default,)
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(PORT_ENV, port, "use a TCP port number, 1-65535")
    return (f"{default.rsplit(':', 1)[0]}:{int(port)}",)


def secure_folder(flag: str | None = None, env: Mapping[str, str] | None = None) -> str | None:
    """The ``procmem certs`` folder of a secured bus: ``--secure``, then ``$PROCMEM_SECURE``; None: open bus."""
    return flag or _env(SECURE_ENV, env)


def log_level(env: Mapping[str, str] | None = None) -> str:
    """The default of ``--log-level``: ``$PROCMEM_LOG`` or ``info``."""
    return _env(LOG_ENV, env) or "info"


def model(flag: str | None = None, env: Mapping[str, str] | None = None) -> str | None:
    """The perception model file: ``--model``, then ``$PROCMEM_MODEL``; None for the bundled one."""
    return flag or _env(MODEL_ENV, env)


def replica(flag: str | None = None, env: Mapping[str, str] | None = None) -> tuple[int, int]:
    """Which replica a scaled service is, as (K, N) from ``--replica K/N``, then ``$PROCMEM_REPLICA``,
    then 1/1 (the only one); ConfigError for anything but 1 <= K <= N."""
    text = flag or _env(REPLICA_ENV, env) or "1/1"
    k, sep, n = text.partition("/")
    if not (sep and k.isdigit() and n.isdigit() and 1 <= int(k) <= int(n)):
        raise ConfigError("--replica", text, "use K/N with 1 <= K <= N, e.g. 2/3")
    return int(k), int(n)


def replicas(service: str, flag: int | None = None, env: Mapping[str, str] | None = None) -> int:
    """How many replicas of ``service`` run: the flag, then ``$PROCMEM_<SERVICE>_REPLICAS``, then 1."""
    text = str(flag) if flag is not None else _env(replicas_env(service), env) or "1"
    if not text.isdigit() or int(text) < 1:
        raise ConfigError(f"--{service}-replicas", text, "must be a whole number >= 1")
    return int(text)


def replicas_env(service: str) -> str:
    """The variable ``procmem up --scale`` sets in every service's environment."""
    return f"PROCMEM_{service.upper()}_REPLICAS"


def skin(flag: str | None = None, env: Mapping[str, str] | None = None) -> str:
    """The skin detector: ``--skin``, then ``$PROCMEM_SKIN``, then ``rule`` (``histogram`` is the
    bundled skin model; anything else a skin model file)."""
    return flag or _env(SKIN_ENV, env) or "rule"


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
    secure: str | None = None
    """A ``procmem certs`` folder: mutual TLS as ``identity`` (None: the program's own identity)."""
    identity: str | None = None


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
        help=f"endpoint to connect to (default ${CONNECT_ENV}, else tcp/127.0.0.1:${PORT_ENV}, else {DEFAULT_ENDPOINT})",
    )
    g.add_argument("-l", "--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on")
    g.add_argument(
        "-c",
        "--zenoh-config",
        metavar="FILE",
        help=f"a Zenoh JSON5 config file, applied first (${ZENOH_CONFIG_ENV})",
    )
    g.add_argument(
        "--secure",
        metavar="DIR",
        help=f"mutual TLS with a certificate of `procmem certs DIR` (${SECURE_ENV}); endpoints are tls/",
    )
    g.add_argument(
        "--identity",
        metavar="NAME",
        help=f"with --secure: whose certificate (${IDENTITY_ENV}; default the program's: see docs/deploy.md)",
    )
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
    secure = secure_folder(args.secure, env)
    config_file = args.zenoh_config or _env(ZENOH_CONFIG_ENV, env)
    if secure and config_file:
        raise ConfigError("--secure", secure, "takes the place of --zenoh-config; give one of them")
    cfg = BusConfig(
        mode=mode,
        connect=connect(args.connect, env, secure=bool(secure)),
        listen=tuple(args.listen or ()),
        config_file=config_file,
        namespace=namespace(args.namespace, env),
        qos=cast(QosMode, qos_value),
        secure=secure,
        identity=args.identity or _env(IDENTITY_ENV, env),
    )
    if secure:
        check_secure_endpoints(cfg)
    return cfg


PROTOCOL_ENV = "PROCMEM_PROTOCOL"
"""compose.yaml's local endpoints are ``${PROCMEM_PROTOCOL:-tcp}/127.0.0.1:...``; ``tls`` when secured."""


def launch_environment(
    base: Mapping[str, str], *, secure: str | None = None, zenoh_config: str | None = None
) -> dict[str, str]:
    """The environment ``procmem up`` gives compose.yaml and its processes for a secured bus or a
    Zenoh config file, and the model files of ``base`` (absolute paths: the services run in the
    compose file's folder)."""
    env = dict(base)
    for name in (MODEL_ENV, SKIN_ENV):
        if env.get(name) and env[name] not in SKIN_NAMES:
            env[name] = os.path.abspath(env[name])
    if secure:
        env[SECURE_ENV], env[PROTOCOL_ENV] = os.path.abspath(secure), "tls"
    if zenoh_config:
        env[ZENOH_CONFIG_ENV] = os.path.abspath(zenoh_config)
    return env


def launcher_bus_config(connect: tuple[str, ...], env: Mapping[str, str], timeout_ms: int) -> BusConfig:
    """How the launcher watches the services it starts: with the config they read from ``env``."""
    return BusConfig(
        connect=connect,
        config_file=_env(ZENOH_CONFIG_ENV, env),
        secure=secure_folder(None, env),
        connect_timeout_ms=timeout_ms,
    )


def check_secure_endpoints(cfg: BusConfig) -> None:
    """A secured router takes TLS only: a tcp/ endpoint would just time out, so say so now."""
    for endpoint in (*cfg.connect, *cfg.listen):
        if not endpoint.startswith(SECURE_PROTOCOLS):
            raise ConfigError("endpoint", endpoint, "a secured bus (--secure) takes tls/ endpoints only")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now (for programs that start their own router)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
