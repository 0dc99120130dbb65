"""``tune``: settings chosen inside the data it is given, deterministic, never from the test fold."""

from __future__ import annotations

import pytest

from procmem.core.emart import ProceduralMemory
from procmem.core.memory_eval import Episode, nested
from procmem.core.tune import KS, best_threshold, candidates, cues, folds, tune

DEFAULTS = {"mode": "seed", "alpha_f3": 0.1, "horizon": 0, "vote": None, "rho_f2_recall": 0.0}


def distinct_tasks(group: str) -> list[Episode]:
    """Tasks that differ from their first execution: every candidate recognises them all."""
    return [
        Episode(f"task{i}", group, [(f"o{i}", "grasp"), (f"o{i}", "move"), (f"o{i}", "place")])
        for i in range(3)
        for _ in range(3)
    ]


def order_tasks(group: str) -> list[Episode]:
    """Two tasks of the same executions in opposite order: the paper's mode A gets k = 1 wrong
    (it prefers the procedure ending with the cue), an order-aware mode does not."""
    ab = [("a", "grasp"), ("b", "grasp")]
    return [Episode("ab", group, ab) for _ in range(3)] + [Episode("ba", group, ab[::-1]) for _ in range(3)]


def test_candidates_start_with_the_defaults_and_grow_in_changes() -> None:
    grid = candidates()
    assert grid[0] == DEFAULTS
    changes = [sum(c[k] != DEFAULTS[k] for k in c) for c in grid]
    assert changes == sorted(changes)
    assert {c["mode"] for c in grid} == {"seed", "ordered", "prefix"}
    for c in grid:
        ProceduralMemory(**c)  # every candidate is a valid setting


def test_folds_are_contiguous_blocks_per_name() -> None:
    names = ["a"] * 6 + ["b"] * 3 + ["a"] * 3
    assert folds(names, 3) == [0, 0, 0, 1, 1, 1, 0, 1, 2, 2, 2, 2]


def test_cues_count_the_whole_sequence_for_every_longer_k() -> None:
    seq = [("x", "1"), ("y", "1")]
    assert cues(seq) == [([("x", "1")], 1), (seq, len(KS) - 1)]


@pytest.mark.slow
def test_order_matters_only_when_the_data_says_so() -> None:
    plain = [e for e in distinct_tasks("g")]
    chosen = tune([e.executions for e in plain], [e.task for e in plain])
    assert {k: chosen[k] for k in DEFAULTS} == DEFAULTS  # all candidates tie: the simplest wins
    both = plain + order_tasks("g")
    ordered = tune([e.executions for e in both], [e.task for e in both])
    # only one-execution cues need order here (two are whole sequences): the readout of length 1
    assert ordered["mode"] == "seed" and ordered["readout"][0]["mode"] != "seed"
    one = tune([e.executions for e in both], [e.task for e in both], by_length=False)
    assert one["mode"] != "seed" and all(set(e) <= {"threshold"} for e in one.get("readout", []))
    for params in (ordered, one):
        mem = ProceduralMemory(**params)
        for e in both:
            mem.learn(e.executions, e.task)
        assert mem.predict([[("a", "grasp")], [("b", "grasp")]]) == ["ab", "ba"]


@pytest.mark.slow
def test_nested_tunes_on_the_training_folds_only() -> None:
    """The test fold holds the data that would change the choice: peeking would show in the params."""
    episodes = distinct_tasks("g1") + distinct_tasks("g2") + order_tasks("g2")
    report = nested(episodes)
    by_fold = {f["fold"]: f["params"] for f in report["folds"]}
    train_g1 = [e for e in episodes if e.group == "g1"]
    assert by_fold["g2"] == tune([e.executions for e in train_g1], [e.task for e in train_g1])
    assert {k: by_fold["g2"][k] for k in DEFAULTS} == DEFAULTS
    everything = tune([e.executions for e in episodes], [e.task for e in episodes])
    one = [ProceduralMemory(**p).recall_params(1)["mode"] for p in (everything, by_fold["g2"])]
    assert one[0] != one[1] == "seed"  # what seeing g2 would have chosen for one-execution cues


@pytest.mark.slow
def test_tune_is_deterministic_and_needs_two_sequences() -> None:
    data = distinct_tasks("g") + order_tasks("g")
    seqs, names = [e.executions for e in data], [e.task for e in data]
    assert tune(seqs, names) == tune(seqs, names)
    with pytest.raises(ValueError, match="names"):
        tune(seqs, names[:-1])
    with pytest.raises(ValueError, match="two sequences"):
        tune(seqs[:1], names[:1])
    with pytest.raises(ValueError, match="empty"):
        tune([*seqs, []], [*names, "x"])


def test_best_threshold_maximises_balanced_accuracy() -> None:
    known = [(0.9, 1), (0.8, 1), (0.6, 1)]
    unknown = [(0.5, 1), (0.7, 1), (0.0, 1)]
    assert best_threshold(known, unknown) == 0.55  # (0.5, 0.6] and (0.7, 0.8] tie at 5/6: the lower
    assert best_threshold(known, [(0.7, 5), (0.0, 1)]) == 0.75  # weights count
    assert best_threshold(known, []) == 0.0


@pytest.mark.slow
def test_tuned_threshold_tells_a_new_task_from_known_ones() -> None:
    """Tasks share their first step; a task never demonstrated continues differently."""
    data = [
        Episode(f"task{i}", "g", [("cup", "grasp"), (f"o{i}", "move"), (f"o{i}", "place"), (f"o{i}", "push")])
        for i in range(4)
        for _ in range(3)
    ]
    params = tune([e.executions for e in data], [e.task for e in data])
    assert 0.0 < params["threshold"] <= 1.0
    mem = ProceduralMemory(**params)
    for e in data:
        mem.learn(e.executions, e.task)
    assert mem.known(data[0].executions)
    assert not mem.known([("cup", "grasp"), ("new", "move"), ("new", "place")])
    assert not mem.known([]) and not mem.known([("spaceship", "fly")])
    # one execution tells nothing here (every task starts with it): that length's threshold is lower
    assert mem.threshold_for(1) < params["threshold"] and mem.known([("cup", "grasp")])
    # a whole demonstration that stops after a known task's first steps is new; a known one is not
    new = [("cup", "grasp"), ("o0", "move")]
    assert mem.known(new) and not mem.known(new, complete=True)
    assert mem.known(data[0].executions, complete=True)
