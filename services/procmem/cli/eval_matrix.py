"""``procmem eval matrix``: the robustness matrix, rendered from seeds, through perception and voting.

Examples::

    procmem eval matrix --seeds 30000-30012
    procmem eval matrix --seeds 30000-30012 --json --jobs 2
    procmem eval matrix --seeds 7-7 --cells 10:0,30:2,30:2:0.2 --model model.npz

For every cell (frame rate, distractors, frame-drop probability) and every seed, the four tasks
are rendered as full demonstrations (``procmem sim``'s renderer, in memory), their frames run
through the segmentation, recognition and voting services in-process (as ``procmem eval
executions --source perception`` does for a file), and the voted executions are compared with
the truth: per cell, the share of demonstrations whose execution list is exactly the task's, and
the mean segmental edit score. The default cells are 10, 15, 30 and 60 frames/s with 0 and 2
distractors, and 30 frames/s with 20 % of the frames dropped (0 and 2 distractors). Nothing is
written to disk; the same seeds give the same numbers.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from typing import Any

from procmem.errors import ConfigError
from procmem.services.voting_args import add_voting_args, voting_params

DEFAULT_CELLS = "10:0,15:0,30:0,60:0,10:2,15:2,30:2,60:2,30:0:0.2,30:2:0.2"


@dataclass(frozen=True)
class Cell:
    """One condition of the matrix."""

    fps: float
    distractors: int
    drop: float = 0.0

    @property
    def name(self) -> str:
        drop = f", {self.drop:.0%} dropped" if self.drop else ""
        return f"{self.fps:g} fps, {self.distractors} distractors{drop}"


def parse_seeds(text: str) -> list[int]:
    """``A-B`` (inclusive) or ``A``."""
    try:
        first, _, last = text.partition("-")
        seeds = list(range(int(first), int(last or first) + 1))
    except ValueError:
        seeds = []
    if not seeds:
        raise ConfigError("--seeds", text, "give A-B (inclusive, A <= B) or one seed")
    return seeds


def parse_cells(text: str) -> list[Cell]:
    """Comma-separated ``FPS:DISTRACTORS[:DROP]``."""
    cells = []
    for item in text.split(","):
        parts = item.split(":")
        try:
            cell = Cell(float(parts[0]), int(parts[1]), float(parts[2]) if len(parts) > 2 else 0.0)
        except (ValueError, IndexError):
            raise ConfigError("--cells", item, "give FPS:DISTRACTORS[:DROP], e.g. 30:2:0.2") from None
        if not (5 <= cell.fps <= 60 and 0 <= cell.distractors <= 3 and 0 <= cell.drop < 1):
            raise ConfigError("--cells", item, "fps 5-60, distractors 0-3, drop in [0, 1)")
        cells.append(cell)
    return cells


def register(sub: Any) -> None:
    p = sub.add_parser(
        "matrix",
        help="render the four tasks per condition from seeds; exact and edit per cell",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--seeds", required=True, metavar="A-B", help="render seeds, inclusive")
    p.add_argument("--cells", default=DEFAULT_CELLS, metavar="FPS:D[:DROP],...", help="conditions")
    p.add_argument("--model", metavar="NPZ", help="perception model (default: the bundled one)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    add_voting_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=run)


_BUILD: Any = None
"""The perception services factory, set before the workers fork."""


def evaluate(job: tuple[Cell, int, str, dict[str, float]]) -> dict[str, Any]:
    """One rendered demonstration through perception and voting, scored."""
    from procmem.adapters.sim import sim_controls, sim_frames
    from procmem.cli.eval_executions import evaluate_stream
    from procmem.core.sim import SimConfig, Simulation
    from procmem.wire import keys

    cell, seed, task, params = job
    sim = Simulation(SimConfig(task, seed, fps=cell.fps, distractors=cell.distractors, drop=cell.drop))
    before, after = sim_controls(sim)

    def stream() -> Any:
        for mark in before:
            yield keys.DEMO_CONTROL.suffix, mark
        for frame, truth in sim_frames(sim):
            yield keys.FRAME.suffix, frame
            yield keys.TRUTH.suffix, truth
        for mark in after:
            yield keys.DEMO_CONTROL.suffix, mark

    row = evaluate_stream(f"{task} seed {seed}", stream(), params, _BUILD)
    return {"task": task, "seed": seed, **row}


def run(args: argparse.Namespace) -> int:
    global _BUILD
    import multiprocessing

    from procmem.cli.eval_executions import pairs, perception_services
    from procmem.core.tasks import TASKS

    seeds, cells = parse_seeds(args.seeds), parse_cells(args.cells)
    if args.jobs < 1:
        raise ConfigError("--jobs", args.jobs, "must be >= 1")
    params = voting_params(args)
    _BUILD = perception_services(args.model)
    jobs = [(cell, seed, task, params) for cell in cells for seed in seeds for task in TASKS]
    if args.jobs == 1:
        rows = [evaluate(j) for j in jobs]
    else:
        with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
            rows = pool.map(evaluate, jobs, chunksize=1)
    report = []
    for i, cell in enumerate(cells):
        mine = rows[i * len(seeds) * len(TASKS) : (i + 1) * len(seeds) * len(TASKS)]
        report.append(
            {
                "fps": cell.fps,
                "distractors": cell.distractors,
                "drop": cell.drop,
                "recordings": len(mine),
                "exact": sum(r["exact"] for r in mine),
                "exact_fraction": sum(r["exact"] for r in mine) / len(mine),
                "edit": sum(r["edit"] for r in mine) / len(mine),
                "frame_accuracy": sum(r["frame_accuracy"] for r in mine) / len(mine),
                "failures": [
                    {"task": r["task"], "seed": r["seed"], "truth": r["truth"], "executions": r["executions"]}
                    for r in mine
                    if not r["exact"]
                ],
            }
        )
    if args.json:
        print(json.dumps({"seeds": [seeds[0], seeds[-1]], **params, "cells": report}, indent=2))
        return 0
    print(f"seeds {seeds[0]}-{seeds[-1]}, the four tasks each: exact execution lists, mean edit score")
    for c, cell in zip(report, cells, strict=True):
        print(
            f"{cell.name:<36} exact {c['exact']:>3}/{c['recordings']:<3} ({c['exact_fraction']:6.1%})"
            f"  edit {c['edit']:.4f}  frames right {c['frame_accuracy']:.1%}"
        )
        for f in c["failures"]:
            print(f"    {f['task']} seed {f['seed']}: {pairs(f['executions'])}")
    return 0
