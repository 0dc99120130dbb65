"""``procmem schemas``: list message types, or write/check the JSON Schema files.

Examples::

    procmem schemas                  # name, major version and Zenoh encoding of each message
    procmem schemas --write schemas  # regenerate the schemas/ folder from the dataclasses
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "schemas",
        help="list message schemas or write them as JSON Schema files",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--write", metavar="DIR", help="write <Name>.json for every message type into DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from procmem.wire import codec, messages, schema

    if args.write:
        from procmem.cli._paths import output_folder

        for path in schema.write_all(str(output_folder(args.write, "--write"))):
            print(path)
        return 0
    for cls in messages.TOP_LEVEL:
        print(f"{cls.SCHEMA:<18} v{cls.MAJOR}  {codec.encoding_of(cls)}")
    return 0
