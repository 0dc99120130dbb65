"""How ``procmem eval memory`` measures the procedural memory on real task data (no I/O here).

Every measurement is a cross-validation over the episodes' groups (subjects, or folds): the
memory's settings are chosen by ``tune`` on each fold's training episodes only (nested), then
the memory learns them and is cued with the first k = 1..5 executions of every test episode
(the whole episode if shorter). Two baselines learn the same training episodes in the same run:
bag-of-executions naive Bayes and a longest-matching-prefix vote. No answer counts as wrong.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from procmem.core.emart import Pair, ProceduralMemory
from procmem.core.tune import KS, candidates, corrupt, cues, tune

Predictor = Callable[[list[list[Pair]]], list[str | None]]
WHOLE = 0
"""Open-set cue length standing for the whole episode."""


@dataclass(frozen=True, slots=True)
class Episode:
    task: str
    group: str
    executions: list[Pair]


def splits(episodes: Sequence[Episode]) -> Iterator[tuple[int, str, list[Episode], list[Episode]]]:
    """(index, group, training episodes, test episodes) for each group held out."""
    for i, group in enumerate(sorted({e.group for e in episodes})):
        train = [e for e in episodes if e.group != group]
        test = [e for e in episodes if e.group == group]
        if train and test:
            yield i, group, train, test


def learned(params: dict[str, Any], train: Sequence[Episode]) -> ProceduralMemory:
    mem = ProceduralMemory(**params)
    for e in train:
        mem.learn(e.executions, e.task)
    return mem


def tuned(train: Sequence[Episode], grid: Sequence[dict[str, Any]] | None = None) -> dict[str, Any]:
    return tune([e.executions for e in train], [e.task for e in train], grid=grid)


def ablations() -> dict[str, list[dict[str, Any]]]:
    """Grids for ``tune`` that each allow one mechanism alone (the paper's settings otherwise)."""
    paper = ProceduralMemory().get_params()
    alone = {
        "choice alpha_f3 (mode seed)": {"alpha_f3"},
        "order: mode ordered": {"mode", "alpha_f3"},
        "order: mode prefix": {"mode", "alpha_f3", "horizon"},
        "pooled vote (mode seed)": {"vote", "alpha_f3"},
        "exact F2 recall (mode seed)": {"rho_f2_recall", "alpha_f3"},
    }
    modes = {"order: mode ordered": ("seed", "ordered"), "order: mode prefix": ("seed", "prefix")}
    grids = {
        name: [
            c
            for c in candidates()
            if c["mode"] in modes.get(name, ("seed",))
            and all(v == paper[k] for k, v in c.items() if k not in free)
        ]
        for name, free in alone.items()
    }
    return {**grids, "all": candidates()}


# -- baselines ----------------------------------------------------------------------------------


def naive_bayes(train: Sequence[Episode]) -> Callable[[list[Pair]], str]:
    """Bag of executions: argmax log P(task) + sum log P(e | task), Laplace smoothing."""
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


def predictors(train: Sequence[Episode], params: dict[str, Any]) -> dict[str, Predictor]:
    """The memory with the paper's settings and with ``params``, and both baselines."""
    nb, pv = naive_bayes(train), prefix_vote(train)
    return {
        "memory_seed": learned({}, train).predict,
        "memory_tuned": learned(params, train).predict,
        "naive_bayes": lambda cs: [nb(c) for c in cs],
        "prefix_vote": lambda cs: [pv(c) for c in cs],
    }


# -- measurements -------------------------------------------------------------------------------


def _accuracy(predict: Predictor, test: Sequence[tuple[list[Pair], str]]) -> list[int]:
    """Correct answers per k over the test (sequence, task) pairs."""
    got = predict([list(seq[:k]) for seq, _ in test for k in KS])
    return [sum(got[j * len(KS) + i] == task for j, (_, task) in enumerate(test)) for i in range(len(KS))]


def nested(
    episodes: Sequence[Episode],
    noise: Sequence[float] = (),
    seed: int = 0,
    grid: Sequence[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Accuracy per k of the paper's memory, the tuned memory and both baselines (nested CV).

    With ``noise``, also on test cues whose executions are replaced by random wrong ones at
    those rates (seeded per fold; the memory and baselines learned clean training episodes).
    ``grid`` limits what ``tune`` may choose (``ablations``).
    """
    levels = (0.0, *noise)
    correct: dict[float, dict[str, list[int]]] = {}
    folds, n = [], 0
    for i, group, train, test in splits(episodes):
        params = tuned(train, grid)
        folds.append({"fold": group, "train": len(train), "test": len(test), "params": params})
        methods = predictors(train, params)
        objects = sorted({o for e in train for o, _ in e.executions})
        actions = sorted({a for e in train for _, a in e.executions})
        for li, level in enumerate(levels):
            rng = np.random.default_rng([seed, i, li])
            cues_ = [
                (corrupt(e.executions, level, rng, objects, actions) if level else e.executions, e.task)
                for e in test
            ]
            for name, predict in methods.items():
                per_k = correct.setdefault(level, {}).setdefault(name, [0] * len(KS))
                for k, c in enumerate(_accuracy(predict, cues_)):
                    per_k[k] += c
        n += len(test)
    acc = {level: {m: [c / n for c in v] for m, v in by.items()} for level, by in correct.items()}
    return {
        "episodes": n,
        "tasks": len({e.task for e in episodes}),
        "k": list(KS),
        "folds": folds,
        "accuracy": acc.get(0.0, {}),
        "noise": {f"{level:g}": acc[level] for level in noise if level in acc},
        "seed": seed,
    }


def online(episodes: Sequence[Episode], seed: int = 0) -> dict[str, Any]:
    """Learning curves: episodes learned one at a time in a seeded random order per fold.

    After each, the accuracy (mean over k) on the fold's test episodes, for the paper's settings
    and for the ones tune chose on the fold's training episodes; averaged over folds up to the
    smallest training set.
    """
    curves: dict[str, list[list[float]]] = {"memory_seed": [], "memory_tuned": []}
    folds = []
    for i, group, train, test in splits(episodes):
        params = tuned(train)
        folds.append({"fold": group, "train": len(train), "test": len(test), "params": params})
        order = np.random.default_rng([seed, i]).permutation(len(train))
        test_cues = [(cue, n, e.task) for e in test for cue, n in cues(e.executions)]
        total = len(test) * len(KS)
        for name, p in (("memory_seed", {}), ("memory_tuned", params)):
            mem, curve = ProceduralMemory(**p), []
            for j in order:
                mem.learn(train[j].executions, train[j].task)
                got = mem.predict(cue for cue, _, _ in test_cues)
                curve.append(sum(n * (g == t) for (_, n, t), g in zip(test_cues, got, strict=True)) / total)
            curves[name].append(curve)
    length = min(len(c) for c in curves["memory_tuned"]) if folds else 0
    mean = {m: [float(np.mean([c[j] for c in cs])) for j in range(length)] for m, cs in curves.items()}
    return {"episodes_learned": list(range(1, length + 1)), "accuracy": mean, "folds": folds, "seed": seed}


def auroc(positive: Sequence[float], negative: Sequence[float]) -> float:
    """P(a positive scores above a negative), ties counting half (Mann-Whitney)."""
    if not positive or not negative:
        return float("nan")
    scores = np.concatenate([positive, negative])
    order = np.argsort(scores, kind="stable")
    ranks = np.empty(len(scores))
    ranks[order] = np.arange(1, len(scores) + 1)
    for value in np.unique(scores):  # average ranks of ties
        tied = scores == value
        ranks[tied] = ranks[tied].mean()
    n_pos = len(positive)
    return float((ranks[:n_pos].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * len(negative)))


def open_set(episodes: Sequence[Episode]) -> dict[str, Any]:
    """Leave one task out of training, on top of the folds: its episodes must come out unknown.

    Per cue length (KS, and WHOLE for the whole episode; an episode that ended before its k-th
    execution is asked as a whole demonstration, as the robot saw it end): AUROC for telling unknown
    from known cues of the familiarity, and of the familiarity less the memory's threshold for
    that cue (what ``known`` decides by), over all left-out tasks and per task; accuracy on both (a
    known cue is right when known and recognised as its task, an unknown one when not known).
    """
    lengths = (*KS, WHOLE)
    scores: dict[str, dict[int, dict[bool, list[float]]]] = {
        s: {k: {True: [], False: []} for k in lengths} for s in ("familiarity", "margin")
    }
    by_task: dict[str, dict[int, dict[bool, list[float]]]] = {}
    right: dict[int, dict[bool, int]] = {k: {True: 0, False: 0} for k in lengths}
    count: dict[bool, int] = {True: 0, False: 0}
    thresholds = []
    for task in sorted({e.task for e in episodes}):
        mine = by_task[task] = {k: {True: [], False: []} for k in lengths}
        rest = [e for e in episodes if e.task != task]
        for _, group, train, _ in splits(rest):
            test = [e for e in episodes if e.group == group]
            mem = learned(tuned(train), train)
            thresholds.append(mem.threshold)
            for e in test:
                unknown = e.task == task
                count[unknown] += 1
                for k in lengths:
                    cue = e.executions[:k] if k else e.executions
                    whole = not k or k > len(e.executions)
                    f = mem.familiarity(cue, complete=whole)
                    margin = f - mem.threshold_for(len(cue), whole)
                    known = mem.known(cue, complete=whole)
                    scores["familiarity"][k][unknown].append(f)
                    scores["margin"][k][unknown].append(margin)
                    mine[k][unknown].append(margin)
                    right[k][unknown] += (
                        (not known) if unknown else (known and mem.predict([cue])[0] == e.task)
                    )
    name = {k: str(k) if k else "whole" for k in lengths}

    def roc(v: dict[bool, list[float]]) -> float:
        return auroc([-f for f in v[True]], [-f for f in v[False]])

    return {
        "k": [name[k] for k in lengths],
        "auroc": {name[k]: roc(scores["margin"][k]) for k in lengths},
        "auroc_familiarity": {name[k]: roc(scores["familiarity"][k]) for k in lengths},
        "auroc_by_task": {task: {name[k]: roc(v[k]) for k in lengths} for task, v in by_task.items()},
        "accuracy": {
            name[k]: (right[k][True] + right[k][False]) / max(1, sum(count.values())) for k in lengths
        },
        "unknown_rejected": {name[k]: right[k][True] / max(1, count[True]) for k in lengths},
        "known_right": {name[k]: right[k][False] / max(1, count[False]) for k in lengths},
        "cues": {"unknown": count[True], "known": count[False]},
        "thresholds": thresholds,
    }
