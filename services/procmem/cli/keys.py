"""``procmem keys``: the key space as a table (key, message type, publisher, subscribers, QoS).

Examples::

    procmem keys                    # for namespace 'default'
    procmem keys --namespace lab --markdown
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "keys",
        help="print the key space: key, message type, publisher, subscribers, QoS",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--namespace", "-n", help="namespace (default $PROCMEM_NAMESPACE or 'default')")
    p.add_argument("--markdown", action="store_true", help="a Markdown table (as in the README)")
    p.set_defaults(func=run)


QOS_TEXT = {
    "stream": "live: latest-only (DROP, ring 2); deterministic: BLOCK, reliable",
    "lossless": "BLOCK, reliable, FIFO",
}


def rows(namespace: str) -> list[tuple[str, str, str, str, str]]:
    """One row per key: (key, message type, publisher, subscribers, QoS)."""
    from procmem.wire import keys

    out = [
        (t.key(namespace), t.message.SCHEMA, t.publisher, ", ".join(t.subscribers), QOS_TEXT[t.qos])
        for t in keys.TOPICS
    ]
    out += [
        (
            keys.ack_key(namespace, "<service>"),
            "Ack",
            "every service",
            "replay --lockstep, memory (ack/voting)",
            "BLOCK, reliable; get = last Ack",
        ),
        (
            keys.alive_key(namespace, "<service>"),
            "liveliness token",
            "every service",
            "procmem up, health",
            "-",
        ),
        (
            keys.memory_key(namespace),
            "queryable: ProcedureList, Procedure, TaskRecognition, MemoryStats",
            "memory",
            "apps",
            "get with timeout",
        ),
    ]
    return out


def run(args: argparse.Namespace) -> int:
    from procmem import settings

    namespace = settings.namespace(args.namespace)
    table = rows(namespace)
    if args.markdown:
        print("| key | message type | publisher | subscribers | QoS |")
        print("|---|---|---|---|---|")
        for row in table:
            print("| " + " | ".join(f"`{row[0]}`" if i == 0 else row[i] for i in range(5)) + " |")
        return 0
    width = max(len(r[0]) for r in table)
    for key, msg, pub, subs, qos in table:
        print(f"{key:<{width}}  {msg:<18} {pub:<26} -> {subs:<28} {qos}")
    return 0
