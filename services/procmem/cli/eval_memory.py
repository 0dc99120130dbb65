"""``procmem eval memory``: task recognition from the first k executions on real annotated activities.

Examples::

    procmem eval memory --dataset cad120 --data ../shared/data/cad120-labels
    procmem eval memory --dataset captaincook4d --data ../shared/data/captaincook4d --json

Episodes are built from the annotations, never from video. CAD-120: one episode per video, the
activity is the task, an execution is (the object whose affordance is not ``stationary``, the
sub-activity); ``null`` segments are skipped; folds leave one subject out. CaptainCook4D: one
episode per recording, the recipe is the task, each step one execution (action = the verb before
the first ``-`` of the step description, object = the rest); folds: the recordings of each recipe,
in id order, dealt round-robin into 4 folds (the data has no split files).

Per fold the memory learns every training episode (one F3 node per distinct sequence, named by
its task) and is cued with the first k = 1..5 executions of each test episode (the whole episode
if shorter). Scored: the best candidate's name, for both recall modes, against two baselines
computed in the same run: bag-of-executions naive Bayes (Laplace smoothing) and a
longest-matching-prefix vote. No answer counts as wrong.
"""

from __future__ import annotations

import argparse
import collections
import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

Pair = tuple[str, str]
KS = (1, 2, 3, 4, 5)
FOLDS_CC4D = 4


@dataclass(frozen=True, slots=True)
class Episode:
    task: str
    group: str
    executions: list[Pair]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "memory",
        help="task accuracy from the first k executions (CAD-120, CaptainCook4D)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--dataset", choices=("cad120", "captaincook4d"), required=True)
    p.add_argument("--data", required=True, help="the dataset's annotation directory")
    p.add_argument(
        "--alpha-f3", type=float, default=0.1, help="F3 choice parameter (default 0.1, emart-spec section 4)"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def _rows(path: Path) -> list[list[str]]:
    from procmem.errors import ConfigError

    try:
        with path.open(newline="") as f:
            return [r for r in csv.reader(f) if r]
    except OSError as exc:
        raise ConfigError("--data", str(path), f"cannot read ({exc.strerror})") from None


def load_cad120(root: Path) -> list[Episode]:
    """``Subject*_annotations/<activity>/{activityLabel,labeling}.txt`` -> one episode per video."""
    episodes = []
    for folder in sorted(root.glob("Subject*_annotations/*/")):
        objects: dict[str, tuple[str, list[str]]] = {}
        for video, _, subject, *objs in _rows(folder / "activityLabel.txt"):
            objects[video] = (subject, [o.split(":", 1)[1] for o in objs if ":" in o])
        steps: dict[str, list[Pair]] = collections.defaultdict(list)
        for video, _, _, sub_activity, *affordances in _rows(folder / "labeling.txt"):
            if sub_activity == "null" or video not in objects:
                continue
            names = objects[video][1]
            acted = [names[i] for i, a in enumerate(affordances) if a != "stationary" and i < len(names)]
            steps[video].append((acted[0] if acted else "none", sub_activity))
        episodes += [Episode(folder.name, objects[v][0], s) for v, s in steps.items() if s]
    return episodes


def load_captaincook4d(root: Path) -> list[Episode]:
    """``annotation_csv/`` recordings -> one episode per recording, 4 round-robin folds per recipe."""
    csvs = root / "annotation_csv"
    names = {r[0]: r[1] for r in _rows(csvs / "activity_idx_step_idx.csv")[1:]}
    steps = {r[0]: r[1] for r in _rows(csvs / "step_idx_description.csv")[1:]}

    def execution(step: str) -> Pair:
        verb, _, rest = steps.get(step, f"step{step}-").partition("-")
        return (rest.strip() or f"step{step}", verb.strip().lower())

    recordings = sorted(
        _rows(csvs / "recording_id_step_idx.csv")[1:], key=lambda r: tuple(int(x) for x in r[0].split("_"))
    )
    seen: collections.Counter[str] = collections.Counter()
    episodes = []
    for _rec, activity, step_list in recordings:
        fold = seen[activity] % FOLDS_CC4D
        seen[activity] += 1
        execs = [execution(s.strip()) for s in step_list.split(",") if s.strip()]
        if execs:
            episodes.append(Episode(names.get(activity, activity), f"fold{fold}", execs))
    return episodes


# -- baselines ----------------------------------------------------------------------------------


def naive_bayes(train: Sequence[Episode]) -> Callable[[list[Pair]], str]:
    """Bag of executions: argmax log P(task) + sum log P(e | task), Laplace smoothing."""
    import math

    tasks = sorted({e.task for e in train})
    prior = collections.Counter(e.task for e in train)
    counts = {t: collections.Counter[Pair]() for t in tasks}
    for e in train:
        counts[e.task].update(e.executions)
    vocab = len({x for e in train for x in e.executions}) + 1
    totals = {t: sum(counts[t].values()) for t in tasks}

    def predict(cue: list[Pair]) -> str:
        def score(t: str) -> float:
            return math.log(prior[t]) + sum(math.log((counts[t][x] + 1) / (totals[t] + vocab)) for x in cue)

        return max(tasks, key=score)

    return predict


def prefix_vote(train: Sequence[Episode]) -> Callable[[list[Pair]], str]:
    """Majority task among the training episodes sharing the longest prefix with the cue."""
    order = {t: i for i, t in enumerate(sorted({e.task for e in train}))}

    def common(a: list[Pair], b: list[Pair]) -> int:
        n = 0
        while n < min(len(a), len(b)) and a[n] == b[n]:
            n += 1
        return n

    def predict(cue: list[Pair]) -> str:
        lengths = [common(cue, e.executions) for e in train]
        best = max(lengths)
        votes = collections.Counter(e.task for e, n in zip(train, lengths, strict=True) if n == best)
        return max(votes, key=lambda t: (votes[t], -order[t]))

    return predict


def evaluate(episodes: Sequence[Episode], alpha_f3: float = 0.1) -> dict[str, Any]:
    """Accuracy per k of both memory modes and both baselines, folds = the episodes' groups."""
    from procmem.core.emart import ProceduralMemory

    methods = ("memory_seed", "memory_ordered", "naive_bayes", "prefix_vote")
    correct = {m: [0] * len(KS) for m in methods}
    abstained = {m: [0] * len(KS) for m in methods[:2]}
    groups = sorted({e.group for e in episodes})
    for group in groups:
        train = [e for e in episodes if e.group != group]
        test = [e for e in episodes if e.group == group]
        if not train or not test:
            continue
        mem = ProceduralMemory(alpha_f3=alpha_f3)
        for e in train:
            mem.learn(e.executions, e.task)
        baselines = {"naive_bayes": naive_bayes(train), "prefix_vote": prefix_vote(train)}
        for e in test:
            for i, k in enumerate(KS):
                cue = e.executions[:k]
                for mode in ("seed", "ordered"):
                    found = mem.recognize(cue, mode=mode, top=1)  # type: ignore[arg-type]
                    abstained[f"memory_{mode}"][i] += not found
                    correct[f"memory_{mode}"][i] += bool(found) and found[0].name == e.task
                for name, predict in baselines.items():
                    correct[name][i] += predict(cue) == e.task
    n = sum(1 for e in episodes if e.group in groups) if len(groups) > 1 else 0
    return {
        "episodes": n,
        "tasks": len({e.task for e in episodes}),
        "folds": len(groups),
        "alpha_f3": alpha_f3,
        "k": list(KS),
        "accuracy": {m: [c / n if n else 0.0 for c in correct[m]] for m in methods},
        "no_answer": {m: [a / n if n else 0.0 for a in abstained[m]] for m in abstained},
    }


def run(args: argparse.Namespace) -> int:
    import json

    from procmem.errors import ConfigError

    root = Path(args.data)
    if not root.is_dir():
        raise ConfigError("--data", args.data, "not a directory")
    episodes = load_cad120(root) if args.dataset == "cad120" else load_captaincook4d(root)
    if len({e.group for e in episodes}) < 2:
        raise ConfigError("--data", args.data, f"found no {args.dataset} episodes in two or more folds")
    if args.alpha_f3 <= 0:
        raise ConfigError("--alpha-f3", args.alpha_f3, "must be > 0")
    report = {"dataset": args.dataset, **evaluate(episodes, args.alpha_f3)}
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(
        f"{args.dataset}: {report['episodes']} episodes, {report['tasks']} tasks, {report['folds']} folds, "
        f"alpha_f3 {args.alpha_f3}; task accuracy of the best candidate after the first k executions"
    )
    print(f"{'k':>2} {'memory seed':>12} {'memory ordered':>15} {'naive Bayes':>12} {'prefix vote':>12}")
    acc = report["accuracy"]
    for i, k in enumerate(KS):
        print(
            f"{k:>2} {acc['memory_seed'][i]:>12.3f} {acc['memory_ordered'][i]:>15.3f} "
            f"{acc['naive_bayes'][i]:>12.3f} {acc['prefix_vote'][i]:>12.3f}"
        )
    return 0
