"""``procmem memory export|import|tune``: the memory database to and from JSON; tuned settings.

Examples::

    procmem memory export --db procmem-memory.sqlite3 -o memory.json
    procmem memory import memory.json --db other.sqlite3
    procmem memory tune --dataset cad120 --data ../shared/data/cad120-labels -o params.json

An export lists every demonstration in the order it was learned and the procedures as stored;
an import learns the demonstrations after those already in the database (same-name ones are
consolidated by voting, as the service does), in one transaction. Stop the memory service first:
a running service does not see rows written behind its back. ``tune`` chooses the memory's
settings by cross-validation on every episode of a dataset (``procmem.memory.tune``; the
datasets of ``procmem eval memory``) and writes them as JSON for ``procmem run memory --params``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from procmem.cli.eval_memory import add_dataset_args


def register(sub: Any) -> None:
    p = sub.add_parser(
        "memory",
        help="export or import the procedural memory database as JSON; tune its settings",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    verbs = p.add_subparsers(dest="memory_verb", metavar="VERB", required=True)
    exp = verbs.add_parser("export", help="write the memory as JSON")
    exp.add_argument("--db", default="procmem-memory.sqlite3", help="SQLite memory database")
    exp.add_argument("-o", "--output", help="JSON file (default: stdout)")
    imp = verbs.add_parser("import", help="learn the demonstrations of a JSON export")
    imp.add_argument("file", help="JSON file written by export")
    imp.add_argument("--db", default="procmem-memory.sqlite3", help="SQLite memory database")
    tune = verbs.add_parser("tune", help="choose the memory's settings on a dataset, write them as JSON")
    add_dataset_args(tune)
    tune.add_argument("-o", "--output", help="JSON file (default: stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json

    from procmem.errors import ConfigError, StoreError
    from procmem.persistence.store import MemoryStore, export_data, import_data

    if args.memory_verb == "tune":
        return _tune(args)
    if args.memory_verb == "export":
        if not Path(args.db).exists():
            raise StoreError(f"{args.db}: no such memory database")
        store = MemoryStore(args.db)
        try:
            text = json.dumps(export_data(store), indent=1) + "\n"
        finally:
            store.close()
        if args.output:
            try:
                Path(args.output).write_text(text)
            except OSError as exc:
                raise ConfigError("-o/--output", args.output, exc.strerror or str(exc)) from None
        else:
            sys.stdout.write(text)
        return 0
    try:
        data = json.loads(Path(args.file).read_text())
    except (OSError, ValueError) as exc:
        raise StoreError(f"{args.file}: cannot read a JSON memory export ({exc})") from None
    store = MemoryStore(args.db)
    try:
        count = import_data(store, data)
    finally:
        store.close()
    print(f"imported {count} demonstrations into {args.db}", file=sys.stderr)
    return 0


def _tune(args: argparse.Namespace) -> int:
    import json

    from procmem.cli.eval_memory import load
    from procmem.memory import tune

    episodes = load(args.dataset, args.data)
    text = json.dumps(tune([e.executions for e in episodes], [e.task for e in episodes]), indent=1) + "\n"
    if args.output:
        Path(args.output).write_text(text)
    else:
        sys.stdout.write(text)
    return 0
