"""Choosing a ProceduralMemory's settings by cross-validation inside the data it is given.

``tune(sequences, names)`` never looks outside its arguments: it cuts them into folds of its own
(stratified by name, contiguous in the order given), learns every fold but one with each
candidate setting and counts the held-out sequences recognised from their first k = 1..5
executions (the protocol of ``procmem eval memory``), as recorded and again with a tenth of their
executions replaced by random wrong ones (perception makes such mistakes; seeded); the best total
wins, a tie goes to the simpler candidate (fewer changes from the paper's defaults). The familiarity threshold for
``ProceduralMemory.known`` is then chosen by leaving each task out in turn: its sequences are cues
that should come out unknown, the held-out sequences of the other tasks cues that should not.
Everything is deterministic: the same arguments give the same settings.
"""

from __future__ import annotations

import collections
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from procmem.core.emart import MODES, RECALL_PARAMS, Pair, ProceduralMemory

KS = (1, 2, 3, 4, 5)
"""Cue lengths scored: the first k executions of a sequence (the whole sequence if shorter)."""
FOLDS = 3
"""Few, large blocks: recordings come in sessions, and a block should hold whole sessions."""
ALPHAS = (0.1, 1.0, 10.0, 100.0)
"""F3 choice parameters: the paper's 0.1 (prefers short procedures) to 100 (choice by overlap)."""
HORIZONS = (0, 1)
VOTES = (None, 30.0, 10.0, 3.0)
"""Readouts: the single best node, then pooling by name from sharp (30) to broad (3)."""
F2_RECALL = (0.0, 1.0)
"""A cue execution maps to the nearest stored one (the paper), or counts only if stored exactly."""
NOISE = 0.1
"""Share of the held-out executions replaced by random wrong ones in the second copy of the cues."""


def candidates() -> list[dict[str, Any]]:
    """The settings ``tune`` compares, simplest first (fewest differences from the defaults)."""
    defaults = ProceduralMemory().get_params()
    grid = [
        {"mode": mode, "alpha_f3": alpha, "horizon": horizon, "vote": vote, "rho_f2_recall": f2}
        for mode in MODES
        for alpha in ALPHAS
        for horizon in (HORIZONS if mode == "prefix" else HORIZONS[:1])
        for vote in VOTES
        for f2 in F2_RECALL
    ]
    return sorted(grid, key=lambda c: sum(v != defaults[k] for k, v in c.items()))


def folds(names: Sequence[str], n_folds: int = FOLDS) -> list[int]:
    """Stratified, contiguous and deterministic (scikit-learn's StratifiedKFold without shuffling).

    Each name's sequences, in the order given, are cut into ``n_folds`` consecutive blocks: data
    recorded in sessions (one demonstrator after another) keeps a session's near-copies together,
    so the held-out fold looks like a new demonstrator rather than a repeat.
    """
    total = collections.Counter(names)
    seen: collections.Counter[str] = collections.Counter()
    out = []
    for name in names:
        out.append(seen[name] * n_folds // total[name])
        seen[name] += 1
    return out


def corrupt(
    executions: Sequence[Pair], rate: float, rng: np.random.Generator, objects: list[str], actions: list[str]
) -> list[Pair]:
    """Each execution replaced with probability ``rate`` by a random different known one."""
    out = list(executions)
    if len(objects) * len(actions) < 2:
        return out
    for i, pair in enumerate(out):
        if rng.random() < rate:
            wrong = pair
            while wrong == pair:
                wrong = (objects[rng.integers(len(objects))], actions[rng.integers(len(actions))])
            out[i] = wrong
    return out


def cues(sequence: Sequence[Pair]) -> list[tuple[list[Pair], int]]:
    """The distinct cues of a sequence, each with how many of the lengths KS give it."""
    lengths = [min(k, len(sequence)) for k in KS]
    return [(list(sequence[:n]), lengths.count(n)) for n in sorted(set(lengths))]


def tune(
    sequences: Iterable[Sequence[Sequence[str]]],
    names: Iterable[str],
    *,
    grid: Sequence[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """ProceduralMemory keyword parameters chosen by cross-validation on these sequences only.

    ``grid`` replaces ``candidates()`` (same form: dicts of ProceduralMemory parameters, simplest
    first). The result also holds the ``threshold`` for ``known`` and ``episodes=True``: the folds
    learn every sequence as its own episode, so ``consolidate`` must too.
    """
    seqs = [[(str(o), str(a)) for o, a in s] for s in sequences]
    labels = [str(n) for n in names]
    if len(seqs) != len(labels):
        raise ValueError(f"{len(seqs)} sequences but {len(labels)} names")
    if len(seqs) < 2 or not all(seqs):
        raise ValueError("tune needs at least two sequences, none of them empty")
    options = candidates() if grid is None else [dict(c) for c in grid]
    if not options:
        raise ValueError("tune needs at least one candidate setting")
    fold = folds(labels, min(FOLDS, max(collections.Counter(labels).values())))
    totals = _totals(options, seqs, labels, fold)
    chosen = {"episodes": True, **options[int(np.argmax(totals))]}  # equal totals: the first, simplest
    chosen["threshold"] = _threshold(chosen, seqs, labels, fold)
    return chosen


def _learn(params: dict[str, Any], seqs: list[list[Pair]], labels: list[str]) -> ProceduralMemory:
    mem = ProceduralMemory(**params)
    for seq, name in zip(seqs, labels, strict=True):
        mem.learn(seq, name)
    return mem


def _totals(
    options: list[dict[str, Any]], seqs: list[list[Pair]], labels: list[str], fold: list[int]
) -> np.ndarray:
    """Per candidate, the held-out cues recognised right (each counted as often as KS gives it).

    Candidates that learn alike share one learned memory per fold (``set_params`` changes
    recall), and those that differ only in ``vote`` share the cues' scores.
    """
    learning: dict[tuple[Any, ...], dict[tuple[Any, ...], list[int]]] = {}
    for i, c in enumerate(options):
        learn_key = tuple(sorted((k, v) for k, v in c.items() if k not in RECALL_PARAMS))
        score_key = tuple(sorted((k, v) for k, v in c.items() if k in RECALL_PARAMS - {"vote", "threshold"}))
        learning.setdefault((*learn_key, c.get("vote") is None), {}).setdefault(score_key, []).append(i)
    totals = np.zeros(len(options))
    for f in range(max(fold) + 1):
        train = [i for i, g in enumerate(fold) if g != f]
        held = [i for i, g in enumerate(fold) if g == f]
        if not train or not held:
            continue
        objects = sorted({o for i in train for o, _ in seqs[i]})
        actions = sorted({a for i in train for _, a in seqs[i]})
        rng = np.random.default_rng(f)
        noisy = [(corrupt(seqs[i], NOISE, rng, objects, actions), labels[i]) for i in held]
        test = [
            (cue, n, name)
            for seq, name in [*((seqs[i], labels[i]) for i in held), *noisy]
            for cue, n in cues(seq)
        ]
        for by_scores in learning.values():
            first = next(iter(by_scores.values()))[0]
            mem = _learn(options[first], [seqs[i] for i in train], [labels[i] for i in train])
            for score_key, members in by_scores.items():
                mem.set_params(**dict(score_key))
                scored = [(mem.scores(nodes), len(nodes)) for nodes in (mem.cue_nodes(c) for c, _, _ in test)]
                for i in members:
                    mem.set_params(vote=options[i].get("vote"))
                    for ((t, m), steps), (_, n, name) in zip(scored, test, strict=True):
                        best = mem.rank(t, m, steps, 1)
                        totals[i] += n * (best.size > 0 and mem.names_[best[0]] == name)
    return totals


def _threshold(params: dict[str, Any], seqs: list[list[Pair]], labels: list[str], fold: list[int]) -> float:
    """The familiarity threshold with the best balanced accuracy, each task left out in turn."""
    tasks = list(dict.fromkeys(labels))
    n_folds = max(fold) + 1
    if len(tasks) < 2 or n_folds < 2:
        return 0.0
    known: list[tuple[float, int]] = []
    unknown: list[tuple[float, int]] = []
    for t, task in enumerate(tasks):
        held = t % n_folds
        train = [i for i, name in enumerate(labels) if name != task and fold[i] != held]
        if not train:
            continue
        mem = _learn(params, [seqs[i] for i in train], [labels[i] for i in train])
        for i, name in enumerate(labels):
            if name == task or fold[i] == held:
                out = unknown if name == task else known
                out += [(mem.familiarity(cue), n) for cue, n in cues(seqs[i])]
    return best_threshold(known, unknown)


def best_threshold(known: Sequence[tuple[float, int]], unknown: Sequence[tuple[float, int]]) -> float:
    """The threshold t maximising the balanced accuracy of "known iff score > 0 and >= t".

    Scores come weighted ((score, weight) pairs). Every t between two neighbouring scores decides
    alike, so t is the midpoint (the widest margin to both); ties go to the lowest t.
    """
    if not known or not unknown:
        return 0.0
    ks, kw = (np.asarray(v, dtype=float) for v in zip(*known, strict=True))
    us, uw = (np.asarray(v, dtype=float) for v in zip(*unknown, strict=True))
    levels = sorted({0.0, *ks.tolist(), *us.tolist()})
    best_t, best = 0.0, -1.0
    for below, t in zip([0.0, *levels], levels, strict=False):
        hit = kw[(ks > 0) & (ks >= t)].sum() / kw.sum()
        reject = uw[(us <= 0) | (us < t)].sum() / uw.sum()
        if (hit + reject) / 2 > best + 1e-12:
            best_t, best = (below + t) / 2, (hit + reject) / 2
    return float(best_t)
