"""``procmem demo``: learn the paper's four tasks from the bundled demonstrations, recognise them from cues.

Starts the router and the five services from compose.yaml as local processes (no Docker), replays
``recordings/train`` in lockstep so the memory learns, replays ``recordings/cue`` and prints the
activation of every procedure against the number of cue executions (the paper's Figs 9-12) as a
table and a PNG chart, with each recognised task's recalled sequence. Stops everything it started.

It runs from any directory and from an installed wheel: without ``--compose`` it takes
./compose.yaml or the copy installed with procmem; without ``--recordings``, ./recordings, the
checkout's, or (a wheel) it renders the 24 recordings into ``--out``/recordings once with the
renderer (the same bytes as the bundled files, about 10 s of CPU) and reuses them afterwards.

Examples::

    procmem demo
    procmem demo --port 7450 --out /tmp/procmem-demo
    procmem demo -e tcp/127.0.0.1:7450          # a pipeline already running (containers, other hosts)
    procmem demo --secure                       # on a secured bus (mTLS + ACL; certificates in OUT/certs)
    procmem demo -e tls/127.0.0.1:7450 --secure certs   # a running secured pipeline (procmem certs certs)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "demo",
        help="learn the four tasks, then recognise them from partial cues",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--compose",
        "-f",
        type=Path,
        help="compose file (default ./compose.yaml, else the one installed with procmem)",
    )
    p.add_argument(
        "--recordings",
        type=Path,
        help="folder with train/ and cue/ (default ./recordings, the checkout's, or rendered into --out)",
    )
    p.add_argument(
        "--out", type=Path, default=Path("procmem-demo"), help="where the chart, memory and logs go"
    )
    p.add_argument("--port", type=int, default=7447, help="router port on 127.0.0.1 (default 7447)")
    p.add_argument("--window", type=int, default=8, help="lockstep window W (frames in flight)")
    p.add_argument(
        "-e",
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="use the pipeline whose router is at ENDPOINT (its memory should be empty) instead of starting one",
    )
    p.add_argument(
        "--secure",
        nargs="?",
        const="",
        metavar="DIR",
        help="a secured bus with the identities of `procmem certs DIR` (default: made in OUT/certs)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import cv2

    from procmem.workflows.demo import DemoOptions, run_demo
    from procmem.workflows.report import activation_chart, activation_table

    began = time.monotonic()
    opts = DemoOptions(
        compose=args.compose,
        recordings=args.recordings,
        out=args.out,
        port=args.port,
        window=args.window,
        connect=tuple(args.connect),
        secure=None if args.secure is None else Path(args.secure or args.out / "certs"),
    )

    def progress(line: str) -> None:
        print(f"[{time.monotonic() - began:5.1f} s] {line}", flush=True)

    result = run_demo(opts, progress)
    procedures = sorted(result.learned, key=lambda n: result.learned[n].procedure_id)
    acts = result.activations()
    print()
    print("Activation T of every procedure after k cue executions (cf. the paper's Figs 9-12):")
    print(activation_table(acts, procedures, result.recognised()))
    chart = (opts.out / "activations.png").resolve()
    cv2.imwrite(str(chart), activation_chart(acts, procedures))
    (opts.out / "result.json").write_text(result.to_json())
    print(f"\nchart: {chart}; everything learned and recognised: {opts.out / 'result.json'}")
    print("\nRecognised tasks and their recalled full sequences:")
    for (task, k), rec in sorted(result.recognitions.items()):
        steps = " -> ".join(f"{a} {o}" for o, a in rec.sequence)
        print(f"  {task:<13} k={k}: {rec.name}: {steps}")
    total = len(result.cues)
    print(
        f"\n{len(result.learned)} procedures learned; {result.correct}/{total} cues recognised as their task "
        f"({time.monotonic() - began:.1f} s{'' if opts.connect else '; every process stopped'})"
    )
    missing = sorted({task for task, _ in result.cues} - set(result.learned))
    if missing:
        print(f"not learned: {', '.join(missing)}")
    return 0
