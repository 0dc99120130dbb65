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

from procmem.core.emart import MODES, READOUT_PARAMS, Pair, ProceduralMemory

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
BANDS = ((1,), (2,), (3, 4, 5))
"""Cue lengths that share one readout (``tune(by_length=True)``); the last band's readout is the
memory's own, for every longer cue too."""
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
    by_length: bool = True,
) -> dict[str, Any]:
    """ProceduralMemory keyword parameters chosen by cross-validation on these sequences only.

    ``grid`` replaces ``candidates()`` (same form: dicts of ProceduralMemory parameters, simplest
    first). With ``by_length`` the readout is chosen per cue length: the memory's own settings are
    the best for cues of max(KS) executions (and longer), and ``readout`` holds, for each shorter
    length, the recall settings best for cues of that length that differ from them (the learning
    is the same for all: the recall settings of every length are scored on one learned memory).
    The result also holds the ``threshold`` for ``known`` and ``episodes=True``: the folds learn
    every sequence as its own episode, so ``consolidate`` must too.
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
    learning = [_learning(c) for c in options]
    groups = list(dict.fromkeys(learning))  # simplest first
    best: tuple[float, int, list[int]] = (-1.0, 0, [])
    for g in groups:
        members = [i for i, key in enumerate(learning) if key == g]
        readouts = members if not by_length else [i for i, key in enumerate(learning) if key[:-1] == g[:-1]]
        right = _correct(options, members[0], readouts, seqs, labels, fold)  # (readouts, lengths)
        bands = BANDS if by_length else (tuple(range(1, right.shape[1] + 1)),)
        score = np.stack([right[:, [n - 1 for n in band]].sum(axis=1) for band in bands], axis=1)
        own = max(members, key=lambda i: (score[readouts.index(i), -1], -i))  # the longest cues
        per_band = [own] * len(bands)
        for b in range(len(bands) - 1):
            if score[readouts.index(own), b] < score[:, b].max():
                per_band[b] = readouts[int(np.argmax(score[:, b]))]  # the simplest of the best
        total = sum(score[readouts.index(i), b] for b, i in enumerate(per_band))
        if total > best[0]:
            best = (total, own, [i for band, i in zip(bands, per_band, strict=True) for _ in band])
    _, own, per_length = best
    chosen = {"episodes": True, **options[own]}
    mine = {**_DEFAULTS, **chosen}
    entries = []
    for i in per_length:
        theirs = {**_DEFAULTS, **_readout(options[i])}
        entries.append({k: theirs[k] for k in READOUT_PARAMS if theirs[k] != mine[k]})
    if any(entries):
        chosen["readout"] = entries
    *short, chosen["threshold"], chosen["whole_threshold"] = _thresholds(chosen, seqs, labels, fold)
    for band, t in zip(BANDS, short, strict=False):
        for n in band:
            if t != chosen["threshold"]:
                entries[n - 1]["threshold"] = t
    while entries and not entries[-1]:
        entries.pop()
    chosen.pop("readout", None)
    if entries:
        chosen["readout"] = entries
    return chosen


_DEFAULTS = ProceduralMemory().get_params()


def _readout(c: dict[str, Any]) -> dict[str, Any]:
    """The recall settings of a candidate (what one ``readout`` entry may hold)."""
    return {k: v for k, v in c.items() if k in READOUT_PARAMS}


def _learning(c: dict[str, Any]) -> tuple[Any, ...]:
    """What a candidate learns with: its other parameters, and whether names are learned apart
    (``vote`` set). alpha_f3 only chooses at recall when rho_f3 = 1 (among the nodes a sequence
    resonates with, the smallest wins whatever alpha), so it is a recall setting then."""
    free = set(READOUT_PARAMS) | {"readout"}
    if c.get("rho_f3", _DEFAULTS["rho_f3"]) < 1.0:
        free.discard("alpha_f3")
    return (*sorted((k, v) for k, v in c.items() if k not in free), c.get("vote") is not None)


def _learn(params: dict[str, Any], seqs: list[list[Pair]], labels: list[str]) -> ProceduralMemory:
    mem = ProceduralMemory(**params)
    for seq, name in zip(seqs, labels, strict=True):
        mem.learn(seq, name)
    return mem


def _correct(
    options: list[dict[str, Any]],
    learner: int,
    readouts: list[int],
    seqs: list[list[Pair]],
    labels: list[str],
    fold: list[int],
) -> np.ndarray:
    """Held-out cues recognised right, per readout candidate and cue length (1..max(KS); each cue
    counted as often as KS gives it), all on memories learned with ``options[learner]``.

    Readouts that differ only in ``vote`` share the cues' scores.
    """
    by_scores: dict[tuple[Any, ...], list[int]] = {}
    for r, i in enumerate(readouts):
        p = {**_DEFAULTS, **options[i]}
        by_scores.setdefault(
            (p["mode"], p["alpha_f3"], p["horizon"], p["rho_f2_recall"], p["rho_f3_recall"]), []
        ).append(r)
    right = np.zeros((len(readouts), max(KS)))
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
        mem = _learn(options[learner], [seqs[i] for i in train], [labels[i] for i in train])
        for (mode, alpha, horizon, rho2, rho3), members in by_scores.items():
            scored = [
                (mem.scores(nodes, mode, alpha=alpha, horizon=horizon), len(nodes))
                for nodes in (mem.cue_nodes(c, rho2) for c, _, _ in test)
            ]
            for r in members:
                vote = options[readouts[r]].get("vote")
                for ((t, m), steps), (cue, n, name) in zip(scored, test, strict=True):
                    best = mem.rank(t, m, steps, 1, vote=vote, rho=rho3)
                    right[r, len(cue) - 1] += n * (best.size > 0 and mem.names_[best[0]] == name)
    return right


def open_cues(sequence: Sequence[Pair]) -> list[tuple[list[Pair], int, bool]]:
    """The open-set cues of a sequence: (cue, weight, whole demonstration?). The first k executions
    for each k in KS the sequence reaches (not yet known to be whole), and the whole sequence,
    weighted once more for each k it falls short of (its end was seen before the k-th execution)."""
    out = [(list(sequence[:k]), 1, False) for k in KS if k <= len(sequence)]
    return [*out, (list(sequence), 1 + sum(k > len(sequence) for k in KS), True)]


def _thresholds(
    params: dict[str, Any], seqs: list[list[Pair]], labels: list[str], fold: list[int]
) -> list[float]:
    """Familiarity thresholds with the best balanced accuracy, each task left out in turn: one per
    band of cue lengths (BANDS; the last for every longer cue) and one for whole demonstrations."""
    tasks = list(dict.fromkeys(labels))
    n_folds = max(fold) + 1
    if len(tasks) < 2 or n_folds < 2:
        return [0.0] * (len(BANDS) + 1)
    band = {n: b for b, lengths in enumerate(BANDS) for n in lengths}
    known: list[list[tuple[float, int]]] = [[] for _ in range(len(BANDS) + 1)]
    unknown: list[list[tuple[float, int]]] = [[] for _ in range(len(BANDS) + 1)]
    for t, task in enumerate(tasks):
        held = t % n_folds
        train = [i for i, name in enumerate(labels) if name != task and fold[i] != held]
        if not train:
            continue
        mem = _learn(params, [seqs[i] for i in train], [labels[i] for i in train])
        for i, name in enumerate(labels):
            if name == task or fold[i] == held:
                out = unknown if name == task else known
                for cue, n, whole in open_cues(seqs[i]):
                    b = len(BANDS) if whole else band.get(len(cue), len(BANDS) - 1)
                    out[b].append((mem.familiarity(cue, complete=whole), n))
    return [best_threshold(k, u) for k, u in zip(known, unknown, strict=True)]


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
