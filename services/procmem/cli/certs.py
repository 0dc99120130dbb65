"""``procmem certs DIR``: a CA, certificates and Zenoh configs for a secured bus (mTLS + ACL).

Makes (or completes) DIR: ``ca.pem``/``ca.key``, a certificate and key per identity (``router``,
the five services, ``monitor`` for health checks, and each app), ``router.json5`` (mTLS only, a
deny-by-default ACL generated from what each service declares) and ``<identity>.json5`` for
every client. Running it again keeps the CA and the existing certificates and adds what is missing.
Then ``procmem up --secure DIR`` runs the secured pipeline; see docs/deploy.md.

Examples::

    procmem certs certs                              # identities: router, services, monitor, app
    procmem certs certs --app dashboard --app arm    # two more app identities
    procmem certs certs --host localhost --host 127.0.0.1 --host 10.0.0.5   # router reachable there
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "certs",
        help="make a CA, certificates and Zenoh configs for a secured bus",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("folder", type=Path, metavar="DIR", help="where the CA, certificates and configs go")
    p.add_argument(
        "--app", action="append", default=[], metavar="NAME", help="an app identity (repeatable; default app)"
    )
    p.add_argument(
        "--host",
        action="append",
        metavar="NAME",
        help="a name or address clients reach the router by (repeatable; default localhost, 127.0.0.1, router)",
    )
    p.add_argument("--days", type=int, default=730, help="validity of the certificates (default 730)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from procmem.cli._paths import output_folder
    from procmem.errors import InputError
    from procmem.secure.config import write_deployment

    output_folder(args.folder, "DIR")
    try:
        lines = write_deployment(
            args.folder, tuple(args.app), tuple(args.host) if args.host else None, args.days
        )
    except OSError as exc:
        raise InputError(f"{args.folder}: cannot write the certificates: {exc.strerror}") from None
    for line in lines:
        print(f"certs: {line}")
    return 0
