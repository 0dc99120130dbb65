"""``procmem watch [KEY]``: print the decoded messages on a procmem key expression, live.

Like ``ros2 topic echo``: one compact line per message (key, schema, seq and the other fields;
bytes shown as ``<N bytes>``, sequences of executions in full as ``[bottle:grasp bottle:move]``
(the recall query's spelling), candidates as ``name T=activation m=match``, other long lists as
``[N items]``). A payload that does not decode is shown
as ``REJECTED`` with the reason, and watching goes on. Ctrl-C exits 0.

Examples::

    procmem watch                           # everything under procmem/<namespace>/**
    procmem watch task/recognized           # relative to the namespace
    procmem watch 'procmem/lab/execution/**' --count 10
    procmem watch frame --json              # full JSON lines (bytes as base64)
    procmem watch frame --raw               # undecoded: encoding, size and the first bytes
"""

from __future__ import annotations

import argparse
from typing import Any

LIST_ITEMS = 4
"""Lists longer than this (or holding maps) are summarised by their length."""
TEXT_CHARS = 60


def register(sub: Any) -> None:
    from procmem.settings import add_bus_args

    p = sub.add_parser(
        "watch",
        help="print decoded messages of a key expression live",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "key", nargs="?", default="**", help="key expression, absolute or relative to the namespace"
    )
    p.add_argument("--count", type=int, metavar="N", help="exit after N messages")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="one full JSON object per line")
    out.add_argument("--raw", action="store_true", help="do not decode: encoding, size and first bytes")
    add_bus_args(p)
    p.set_defaults(func=run)


def key_expr(key: str, namespace: str) -> str:
    """An absolute key expression: ``procmem/...`` as given, anything else under the namespace."""
    from procmem.wire import keys

    return key if key.split("/", 1)[0] == keys.ROOT else f"{keys.ROOT}/{namespace}/{key}"


def _is_pair(value: Any) -> bool:
    return isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) for v in value)


def _compact(value: Any) -> str:
    import json

    if isinstance(value, list) and value and all(map(_is_pair, value)):
        return "[" + " ".join(f"{o}:{a}" for o, a in value) + "]"
    if isinstance(value, list) and value and all(isinstance(v, dict) and "activation" in v for v in value):
        return "[" + ", ".join(f"{c['name']} T={c['activation']:.4g} m={c['match']:.4g}" for c in value) + "]"
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return "{" + " ".join(f"{k}={_compact(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        text = json.dumps(value, separators=(",", ":"), default=lambda b: f"<{len(b)} bytes>")
        if len(value) > LIST_ITEMS or len(text) > TEXT_CHARS or any(isinstance(v, dict) for v in value):
            return f"[{len(value)} item{'' if len(value) == 1 else 's'}]"
        return text
    if isinstance(value, str):
        return json.dumps(value) if " " in value or not value else value
    return str(value)


def line(key: str, payload: bytes, encoding: str) -> str:
    """The compact line for one sample (never raises on bad input)."""
    from procmem.errors import SchemaError
    from procmem.wire import codec

    try:
        msg = codec.decode(payload, encoding)
    except SchemaError as exc:
        return f"{key} REJECTED ({exc.kind}): {exc}  [{len(payload)} bytes, {encoding}]"
    body = codec.to_dict(msg)
    head = [key, f"{msg.SCHEMA}/{msg.MAJOR}"]
    if "seq" in body:
        head.append(f"seq={body.pop('seq')}")
    return " ".join(head + [f"{k}={_compact(v)}" for k, v in body.items()])


def json_line(key: str, payload: bytes, encoding: str) -> str:
    """One full JSON object: key, schema and the message (bytes base64), or the rejection."""
    import base64
    import json

    from procmem.errors import SchemaError
    from procmem.wire import codec

    try:
        msg = codec.decode(payload, encoding)
    except SchemaError as exc:
        out: dict[str, Any] = {"key": key, "rejected": exc.kind, "reason": str(exc), "encoding": encoding}
    else:
        out = {"key": key, "schema": f"{msg.SCHEMA}/{msg.MAJOR}", "message": codec.to_dict(msg)}
    return json.dumps(out, default=lambda b: base64.b64encode(b).decode("ascii"))


def raw_line(key: str, payload: bytes, encoding: str) -> str:
    return f"{key} {encoding} {len(payload)} bytes {payload[:16].hex()}"


def run(args: argparse.Namespace) -> int:
    import logging
    import os
    import sys

    import zenoh

    from procmem import bus
    from procmem.errors import ConfigError

    cfg = bus.bus_config_from_args(args)
    expr = key_expr(args.key, cfg.namespace)
    fmt = raw_line if args.raw else json_line if args.json else line
    stop = bus.stop_on_signals()
    seen = 0
    with bus.Bus(cfg, "watch") as b:
        inbox = bus.Inbox()
        try:
            b.subscribe([expr], inbox)
        except zenoh.ZError as exc:
            reason = str(exc).splitlines()[0].split(" at /")[0]  # drop zenoh's Rust source location
            raise ConfigError("key expression", expr, reason) from None
        logging.getLogger(__name__).info("watch: listening on %s", expr)
        while not stop.is_set() and (args.count is None or seen < args.count):
            item = inbox.get(timeout=0.1)
            if item is None:
                continue
            try:
                print(fmt(*item), flush=True)
            except BrokenPipeError:  # `procmem watch | head`: the reader is done, so are we
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                break
            seen += 1
    if sys.stdout.isatty():
        print(f"{seen} messages", file=sys.stderr)
    return 0
