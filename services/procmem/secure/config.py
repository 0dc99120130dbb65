"""A secured deployment folder: certificates, the router's config (mTLS + ACL) and one client
config per identity, as Zenoh JSON5 files any Zenoh program can load.

``procmem ... --secure DIR`` loads ``DIR/<identity>.json5`` and points its TLS paths at ``DIR``
again, so a folder mounted elsewhere (a container's ``/certs``) still works.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from procmem.errors import ConfigError
from procmem.secure import acl
from procmem.secure.certs import CA_FILE, DEFAULT_DAYS, Authority, cert_path, key_path

CONFIG_SUFFIX = ".json5"
DEFAULT_HOSTS = ("localhost", "127.0.0.1", acl.ROUTER)
"""Names the router's certificate holds by default: loopback, and compose's service name."""
FIXED = frozenset({acl.ROUTER, acl.SOURCE, acl.MONITOR, "segmentation", "recognition", "voting", "memory"})
"""Identities every deployment has; any other certificate in the folder is an app's."""
_IDENTITY = re.compile(r"^[a-z0-9][a-z0-9_-]*$")
HEADER = (
    "// Written by `procmem certs`; run it again to update (it keeps the CA and existing certificates).\n"
)


PROGRAM_IDENTITY = {
    "replay": acl.SOURCE,
    "health": acl.MONITOR,
    "launcher": acl.MONITOR,
    "watch": acl.DEFAULT_APP,
    "demo": acl.DEFAULT_APP,
}
"""Whose certificate a program uses by default; a service or the router uses its own name's."""


def identity_for(program: str) -> str:
    return PROGRAM_IDENTITY.get(program, program)


def config_path(folder: Path, identity: str) -> Path:
    return folder / f"{identity}{CONFIG_SUFFIX}"


def tls_settings(folder: Path, identity: str, *, listen: bool) -> dict[str, Any]:
    """Zenoh's ``transport/link/tls`` block: the CA, this identity's certificate and key, mTLS on."""
    side = "listen" if listen else "connect"
    return {
        "root_ca_certificate": str(folder.resolve() / CA_FILE),
        f"{side}_certificate": str(cert_path(folder.resolve(), identity)),
        f"{side}_private_key": str(key_path(folder.resolve(), identity)),
        "enable_mtls": True,
    }


def router_config(folder: Path, grants: dict[str, acl.Grants]) -> dict[str, Any]:
    return {
        "mode": "router",
        "transport": {"link": {"tls": tls_settings(folder, acl.ROUTER, listen=True)}},
        "access_control": acl.access_control(grants),
    }


def client_config(folder: Path, identity: str) -> dict[str, Any]:
    return {"mode": "client", "transport": {"link": {"tls": tls_settings(folder, identity, listen=False)}}}


def check_identity(name: str) -> str:
    if not _IDENTITY.match(name):
        raise ConfigError("identity", name, "use lower-case letters, digits, '_' and '-'")
    return name


def app_identities(folder: Path) -> tuple[str, ...]:
    """The app identities that already have a certificate in ``folder``."""
    names = (p.stem for p in folder.glob("*.pem") if p.name != CA_FILE)
    return tuple(sorted(n for n in names if n not in FIXED))


def write_deployment(
    folder: Path, apps: tuple[str, ...] = (), hosts: tuple[str, ...] | None = None, days: int = DEFAULT_DAYS
) -> list[str]:
    """Make (or complete) ``folder``: CA, certificates, configs. Returns one line per thing done.

    ``apps`` are added to the app identities already there (none there or given: ``app``); ``hosts``
    are the router's names (default: keep its certificate, or ``DEFAULT_HOSTS`` for a new one).
    """
    for app in apps:
        if check_identity(app) in FIXED:
            raise ConfigError("--app", app, "is the name of a procmem service or the router")
    ca = Authority(folder, days)
    done = [f"{'made' if ca.created else 'kept'} the CA {folder / CA_FILE}"]
    every_app = tuple(sorted(set(apps) | set(app_identities(folder)))) or (acl.DEFAULT_APP,)
    grants = acl.deployment_grants(every_app)
    router_hosts = _router_hosts(folder)
    if router_hosts is None or (hosts is not None and router_hosts != set(hosts)):
        hosts = hosts or DEFAULT_HOSTS
        ca.issue(acl.ROUTER, hosts, server=True)
        done.append(f"router certificate for {', '.join(hosts)}")
    for identity in grants:
        if not cert_path(folder, identity).exists():
            ca.issue(identity)
            done.append(f"certificate for {identity}")
    _write(config_path(folder, acl.ROUTER), router_config(folder, grants))
    for identity in grants:
        _write(config_path(folder, identity), client_config(folder, identity))
    done.append(f"configs {', '.join(config_path(folder, i).name for i in (acl.ROUTER, *grants))}")
    return done


def _router_hosts(folder: Path) -> set[str] | None:
    from cryptography import x509

    path = cert_path(folder, acl.ROUTER)
    if not path.exists():
        return None
    cert = x509.load_pem_x509_certificate(path.read_bytes())
    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return set()
    return {str(v) for v in san.get_values_for_type(x509.DNSName)} | {
        str(v) for v in san.get_values_for_type(x509.IPAddress)
    }


def _write(path: Path, config: dict[str, Any]) -> None:
    path.write_text(HEADER + _format(config) + "\n")


def _format(value: Any, indent: str = "") -> str:
    """JSON with one line per ACL rule, subject and policy: maps of maps (or of lists of maps) unfold."""
    inner = indent + "  "
    if isinstance(value, dict) and any(isinstance(v, dict | list) for v in value.values()):
        items = [f"{inner}{json.dumps(k)}: {_format(v, inner)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + f"\n{indent}}}"
    if isinstance(value, list) and any(isinstance(v, dict) for v in value):
        return "[\n" + ",\n".join(f"{inner}{json.dumps(v)}" for v in value) + f"\n{indent}]"
    return json.dumps(value)


def check_deployment(folder: Path) -> None:
    """ConfigError unless ``folder`` is a deployment ``procmem certs`` made (checked before launching)."""
    if not (folder / CA_FILE).is_file() or not config_path(folder, acl.ROUTER).is_file():
        raise ConfigError("--secure", str(folder), f"is not a folder made by `procmem certs {folder}`")


def runtime_settings(folder: Path, identity: str, *, router: bool) -> tuple[Path, dict[str, str]]:
    """The config file to load for ``identity`` and the JSON5 paths to set on it (TLS paths in ``folder``)."""
    path = config_path(folder, identity)
    if not cert_path(folder, identity).exists() or not path.exists():
        raise ConfigError(
            "--secure",
            str(folder),
            f"has no certificate and config for {identity!r}; run `procmem certs {folder}`"
            + ("" if identity in FIXED else f" --app {identity}"),
        )
    return path, {"transport/link/tls": json.dumps(tls_settings(folder, identity, listen=router))}
