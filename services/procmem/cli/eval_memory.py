"""``procmem eval memory``: task recognition from the first k executions on real annotated activities.

Examples::

    procmem eval memory --dataset cad120 --data ../shared/data/cad120-labels
    procmem eval memory --dataset captaincook4d --data ../shared/data/captaincook4d --json
    procmem eval memory --dataset cad120 --data ../shared/data/cad120-labels --online --out docs
    procmem eval memory --dataset cad120 --data ../shared/data/cad120-labels --open-set
    procmem eval memory --dataset episodes --data my-episodes.json

Episodes are built from the annotations, never from video. CAD-120: one episode per video, the
activity is the task, an execution is (the object whose affordance is not ``stationary``, the
sub-activity); ``null`` segments are skipped; folds leave one subject out. CaptainCook4D: one
episode per recording, the recipe is the task, each step one execution (action = the verb before
the first ``-`` of the step description, object = the rest); folds: the recordings of each recipe,
in id order, dealt round-robin into 4 folds (the data has no split files). ``episodes``: a JSON
list of {"task": ..., "executions": [[object, action], ...], "group": ...}; without "group" the
episodes of each task are dealt round-robin into 4 folds.

Nested cross-validation: in every fold ``procmem.memory.tune`` chooses the memory's settings on the
training episodes only (printed per fold); the memory learns them and is cued with the first
k = 1..5 executions of each test episode (the whole episode if shorter). Scored: the best
candidate's name, for the paper's settings and the tuned ones, against two baselines computed in
the same run: bag-of-executions naive Bayes (Laplace smoothing) and a longest-matching-prefix vote.
No answer counts as wrong. ``--noise`` repeats the test with that share of the cue executions
replaced by random wrong ones (seeded). ``--online`` learns each fold's training episodes one at a
time in a seeded random order and writes the learning curve (PNG and JSON); ``--open-set`` also
leaves each task out of training in turn: its episodes must come out unknown.
"""

from __future__ import annotations

import argparse
import collections
import csv
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from procmem.core.memory_eval import Episode

Pair = tuple[str, str]
FOLDS = 4
"""Folds of data without subjects: each task's episodes, in order, dealt round-robin."""
DATASETS = ("cad120", "captaincook4d", "episodes")


def register(sub: Any) -> None:
    p = sub.add_parser(
        "memory",
        help="task accuracy from the first k executions, nested (CAD-120, CaptainCook4D, your episodes)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_dataset_args(p)
    what = p.add_mutually_exclusive_group()
    what.add_argument("--online", action="store_true", help="learning curve, one episode at a time")
    what.add_argument("--open-set", action="store_true", help="leave each task out: it must come out unknown")
    what.add_argument("--ablation", action="store_true", help="nested accuracy with each mechanism alone")
    p.add_argument("--noise", default="0.1,0.2", help="shares of wrong cue executions (default 0.1,0.2)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the noise and the online order")
    p.add_argument("--out", default=".", help="--online: folder for memory-online-<dataset>.png/.json")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=run)


def add_dataset_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", choices=DATASETS, required=True)
    p.add_argument("--data", required=True, help="the dataset's annotation directory (episodes: a JSON file)")


def load(dataset: str, data: str) -> list[Episode]:
    """The episodes of ``--dataset``/``--data``; ConfigError unless they make two or more folds."""
    from procmem.errors import ConfigError

    root = Path(data)
    if dataset == "episodes":
        episodes = load_episodes(root)
    elif not root.is_dir():
        raise ConfigError("--data", data, "not a directory")
    else:
        episodes = load_cad120(root) if dataset == "cad120" else load_captaincook4d(root)
    if len({e.group for e in episodes}) < 2:
        raise ConfigError("--data", data, f"found no {dataset} episodes in two or more folds")
    return episodes


def _rows(path: Path) -> list[list[str]]:
    from procmem.errors import ConfigError

    try:
        with path.open(newline="") as f:
            return [r for r in csv.reader(f) if r]
    except OSError as exc:
        raise ConfigError("--data", str(path), f"cannot read ({exc.strerror})") from None


def load_cad120(root: Path) -> list[Episode]:
    """``Subject*_annotations/<activity>/{activityLabel,labeling}.txt`` -> one episode per video."""
    from procmem.core.memory_eval import Episode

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
    found = [
        (names.get(activity, activity), [execution(s.strip()) for s in step_list.split(",") if s.strip()])
        for _rec, activity, step_list in recordings
    ]
    return _dealt([(task, execs) for task, execs in found if execs])


def load_episodes(path: Path) -> list[Episode]:
    """A JSON list of {"task", "executions": [[object, action], ...], "group" (optional)}."""
    import json

    from procmem.core.memory_eval import Episode
    from procmem.errors import ConfigError

    try:
        found = [
            (str(d["task"]), [(str(o), str(a)) for o, a in d["executions"]], d.get("group"))
            for d in json.loads(path.read_text())
        ]
    except OSError as exc:
        raise ConfigError("--data", str(path), f"cannot read ({exc.strerror})") from None
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise ConfigError("--data", str(path), f"not a JSON list of episodes ({exc!r})") from None
    found = [f for f in found if f[1]]
    if all(group is None for _, _, group in found):
        return _dealt([(task, execs) for task, execs, _ in found])
    return [Episode(task, str(group), execs) for task, execs, group in found]


def _dealt(episodes: list[tuple[str, list[Pair]]]) -> list[Episode]:
    from procmem.core.memory_eval import Episode

    seen: collections.Counter[str] = collections.Counter()
    out = []
    for task, execs in episodes:
        out.append(Episode(task, f"fold{seen[task] % FOLDS}", execs))
        seen[task] += 1
    return out


# -- output -------------------------------------------------------------------------------------


def _shares(text: str) -> list[float]:
    from procmem.errors import ConfigError

    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ConfigError("--noise", text, "use comma-separated numbers") from None
    if any(not 0.0 < v <= 1.0 for v in values):
        raise ConfigError("--noise", text, "shares must be in (0, 1]")
    return values


def _print_folds(folds: list[dict[str, Any]]) -> None:
    """Each fold's recognition settings (its familiarity thresholds are shown by ``--open-set``)."""
    print(
        f"{'fold':<10} {'train':>5} {'test':>4} {'mode':>8} {'alpha_f3':>8} {'horizon':>7} {'vote':>5} "
        f"{'rho_f2_recall':>13}"
    )
    for f in folds:
        p = f["params"]
        print(
            f"{f['fold']:<10} {f['train']:>5} {f['test']:>4} {p['mode']:>8} {p['alpha_f3']:>8g} "
            f"{p['horizon']:>7} {_value(p['vote']):>5} {p['rho_f2_recall']:>13g}"
        )
        for n, entry in enumerate(p.get("readout") or [], 1):
            changes = ", ".join(f"{k} {_value(v)}" for k, v in entry.items() if k != "threshold")
            if changes:
                print(f"  cues of {n} execution{'s' if n > 1 else ''}: {changes}")
    if any(k != "threshold" for f in folds for entry in f["params"].get("readout") or [] for k in entry):
        print("  (the row's settings for every cue length not listed under it)")


def _value(v: Any) -> str:
    return "-" if v is None else f"{v:.3g}" if isinstance(v, float) else str(v)


def _print_accuracy(acc: dict[str, list[float]], ks: list[int]) -> None:
    print(
        f"{'k':>2} {'memory seed':>12} {'memory tuned':>13} {'naive Bayes':>12} {'prefix vote':>12} {'tuned - best':>13}"
    )
    for i, k in enumerate(ks):
        margin = acc["memory_tuned"][i] - max(acc["naive_bayes"][i], acc["prefix_vote"][i])
        print(
            f"{k:>2} {acc['memory_seed'][i]:>12.3f} {acc['memory_tuned'][i]:>13.3f} "
            f"{acc['naive_bayes'][i]:>12.3f} {acc['prefix_vote'][i]:>12.3f} {margin:>+13.3f}"
        )


def run(args: argparse.Namespace) -> int:
    import json

    from procmem.core import memory_eval

    noise = _shares(args.noise)
    episodes = load(args.dataset, args.data)
    head = (
        f"{args.dataset}: {len(episodes)} episodes, {len({e.task for e in episodes})} tasks, "
        f"{len({e.group for e in episodes})} folds"
    )
    if args.online:
        return _online(args, {"dataset": args.dataset, **memory_eval.online(episodes, args.seed)}, head)
    if args.ablation:
        return _ablation(args, episodes, head)
    if args.open_set:
        report = {"dataset": args.dataset, **memory_eval.open_set(episodes)}
    else:
        report = {"dataset": args.dataset, **memory_eval.nested(episodes, noise, args.seed)}
    if args.json:
        print(json.dumps(report, indent=1))
    elif args.open_set:
        _print_open_set(report, head)
    else:
        print(f"{head}; nested: tune chose the settings on each fold's training episodes only")
        _print_folds(report["folds"])
        print(
            "task accuracy of the best candidate after the first k executions (the whole episode if shorter)"
        )
        _print_accuracy(report["accuracy"], report["k"])
        for level, acc in report["noise"].items():
            print(
                f"with {float(level):.0%} of the cue executions replaced by random wrong ones (seed {args.seed})"
            )
            _print_accuracy(acc, report["k"])
    return 0


def _ablation(args: argparse.Namespace, episodes: list[Episode], head: str) -> int:
    import json

    from procmem.core import memory_eval

    runs = {name: memory_eval.nested(episodes, grid=grid) for name, grid in memory_eval.ablations().items()}
    if args.json:
        print(json.dumps({"dataset": args.dataset, "runs": runs}, indent=1))
        return 0
    print(f"{head}; nested accuracy per k when tune may use one mechanism only")
    first = next(iter(runs.values()))
    rows = {"paper (seed)": first["accuracy"]["memory_seed"]}
    rows |= {name: r["accuracy"]["memory_tuned"] for name, r in runs.items()}
    rows |= {name.replace("_", " "): first["accuracy"][name] for name in ("naive_bayes", "prefix_vote")}
    print(f"{'':<28}" + "".join(f"{'k=' + str(k):>7}" for k in first["k"]) + f"{'mean':>7}")
    for name, acc in rows.items():
        print(f"{name:<28}" + "".join(f"{a:>7.3f}" for a in acc) + f"{sum(acc) / len(acc):>7.3f}")
    return 0


def _print_open_set(report: dict[str, Any], head: str) -> None:
    print(f"{head}; open set: each task left out of training in turn, its episodes must come out unknown")
    print(f"cues: {report['cues']['known']} of known tasks, {report['cues']['unknown']} of the left-out one")
    print("AUROC of the familiarity less the memory's threshold for the cue (what known decides by), and of")
    print(
        "the familiarity alone; a cue whose episode ended before k executions is asked as a whole demonstration"
    )
    print(
        f"{'k':>5} {'AUROC':>6} {'(familiarity)':>13} {'accuracy':>9} {'unknown rejected':>17} {'known and right':>16}"
    )
    for k in report["k"]:
        print(
            f"{k:>5} {report['auroc'][k]:>6.3f} {report['auroc_familiarity'][k]:>13.3f} {report['accuracy'][k]:>9.3f} "
            f"{report['unknown_rejected'][k]:>17.3f} {report['known_right'][k]:>16.3f}"
        )
    print("AUROC with each task left out, per k: " + " ".join(f"{k:>5}" for k in report["k"]))
    for task, by_k in report["auroc_by_task"].items():
        print(f"  {task:<36}" + " ".join(f"{by_k[k]:>5.2f}" for k in report["k"]))


def _online(args: argparse.Namespace, report: dict[str, Any], head: str) -> int:
    import json

    import cv2

    from procmem.workflows.report import learning_curve_chart

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    png, js = out / f"memory-online-{args.dataset}.png", out / f"memory-online-{args.dataset}.json"
    js.write_text(json.dumps(report, indent=1) + "\n")
    title = f"{args.dataset}: mean accuracy over k = 1..5 after each learned episode (seed {args.seed})"
    cv2.imwrite(str(png), learning_curve_chart(report["accuracy"], title))
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"{head}; online: each fold's training episodes learned one at a time (seed {args.seed})")
    _print_folds(report["folds"])
    acc, steps = report["accuracy"], len(report["episodes_learned"])
    print(f"{'episodes learned':>16} {'memory seed':>12} {'memory tuned':>13}")
    for s in sorted({s for s in (1, 2, 5, 10, 20, 50, 100, 200) if s <= steps} | {steps}):
        print(f"{s:>16} {acc['memory_seed'][s - 1]:>12.3f} {acc['memory_tuned'][s - 1]:>13.3f}")
    print(f"wrote {png} and {js}")
    return 0
