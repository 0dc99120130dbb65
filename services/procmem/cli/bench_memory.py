"""``procmem bench memory``: recognise and learn with 10 .. 10,000 stored procedures.

Examples::

    procmem bench memory
    procmem bench memory --mode prefix --vote 10
    procmem bench memory --json --sizes 10,100,1000 --queries 100

Random procedures of 3-8 executions over a vocabulary of ``--objects`` objects and the 5 actions,
each named after one of ``--tasks`` tasks (seeded, so every run measures the same memories). At
each size: the median and 95th-percentile time of ``recognize`` for a 3-execution prefix cue of a
stored procedure (top 5 candidates, as the service publishes), of the first such ``recognize``
after a ``learn`` ("after learn": what the service does when a demonstration ends and the next
execution arrives), and of ``learn`` for a new procedure. The memories are built incrementally.
"""

from __future__ import annotations

import argparse
from typing import Any

MODES = ("seed", "ordered", "prefix")
"""procmem.core.emart.MODES, spelled out: building the parser imports no numpy."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "memory",
        help="recognise/learn timings with 10..10,000 stored procedures",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--sizes", default="10,100,1000,10000", help="comma-separated procedure counts")
    p.add_argument("--queries", type=int, default=200, help="recognitions timed per size")
    p.add_argument("--learns", type=int, default=50, help="learns timed per size")
    p.add_argument("--objects", type=int, default=40, help="object vocabulary size")
    p.add_argument("--tasks", type=int, default=100, help="task names the procedures are dealt into")
    p.add_argument("--mode", choices=MODES, default="seed", help="recall mode")
    p.add_argument("--vote", type=float, help="pooled readout by name with this exponent (default: none)")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json
    import time

    import numpy as np

    from procmem.core.emart import ProceduralMemory
    from procmem.core.tasks import ACTIONS
    from procmem.errors import ConfigError

    try:
        sizes = sorted(int(s) for s in args.sizes.split(","))
    except ValueError:
        raise ConfigError("--sizes", args.sizes, "use comma-separated integers") from None
    if not sizes or sizes[0] < 1 or min(args.queries, args.learns, args.tasks) < 1:
        raise ConfigError("--sizes/--queries/--learns/--tasks", args.sizes, "use positive numbers")
    if args.vote is not None and args.vote < 0:
        raise ConfigError("--vote", args.vote, "must be >= 0")
    rng = np.random.default_rng(args.seed)
    objects = [f"object{i}" for i in range(args.objects)]

    def procedure() -> list[tuple[str, str]]:
        n = int(rng.integers(3, 9))
        return [(objects[rng.integers(len(objects))], ACTIONS[rng.integers(len(ACTIONS))]) for _ in range(n)]

    mem = ProceduralMemory(mode=args.mode, vote=args.vote)
    stored: list[list[tuple[str, str]]] = []
    rows = []
    for size in sizes:
        while len(stored) < size:
            stored.append(procedure())
            mem.learn(stored[-1], f"task{len(stored) % args.tasks}")
        cues = [stored[rng.integers(len(stored))][:3] for _ in range(args.queries)]
        rec = []
        for cue in cues:
            t0 = time.perf_counter()
            mem.recognize(cue, top=5)
            rec.append(time.perf_counter() - t0)
        learn, after = [], []
        for _ in range(args.learns):
            seq = procedure()
            t0 = time.perf_counter()
            mem.learn(seq, f"task{len(stored) % args.tasks}")
            t1 = time.perf_counter()
            mem.recognize(stored[rng.integers(len(stored))][:3], top=5)
            after.append(time.perf_counter() - t1)
            learn.append(t1 - t0)
            stored.append(seq)
        rows.append(
            {
                "procedures": size,
                "executions": mem.n_executions,
                "recognize_ms_median": 1e3 * float(np.median(rec)),
                "recognize_ms_p95": 1e3 * float(np.percentile(rec, 95)),
                "after_learn_ms_median": 1e3 * float(np.median(after)),
                "after_learn_ms_p95": 1e3 * float(np.percentile(after, 95)),
                "learn_ms_median": 1e3 * float(np.median(learn)),
                "learn_ms_p95": 1e3 * float(np.percentile(learn, 95)),
            }
        )
    if args.json:
        print(
            json.dumps(
                {"mode": args.mode, "vote": args.vote, "objects": args.objects, "rows": rows}, indent=1
            )
        )
        return 0
    vote = "single best" if args.vote is None else f"vote {args.vote:g}"
    print(
        f"mode {args.mode}, {vote}, {args.objects} objects x {len(ACTIONS)} actions, 3-8 executions each, "
        f"{args.tasks} tasks"
    )
    print(
        f"{'procedures':>10} {'F2 nodes':>8} {'recognize ms':>13} {'(p95)':>7} {'after learn':>11} {'(p95)':>7} "
        f"{'learn ms':>9} {'(p95)':>7}"
    )
    for r in rows:
        print(
            f"{r['procedures']:>10} {r['executions']:>8} {r['recognize_ms_median']:>13.3f} "
            f"{r['recognize_ms_p95']:>7.3f} {r['after_learn_ms_median']:>11.3f} {r['after_learn_ms_p95']:>7.3f} "
            f"{r['learn_ms_median']:>9.3f} {r['learn_ms_p95']:>7.3f}"
        )
    return 0
