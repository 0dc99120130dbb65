"""ProceduralMemory against the worked example of docs/memory.md (golden numbers), readout, noise, repeats, growth."""

from __future__ import annotations

import numpy as np
import pytest

from procmem.core.emart import MODES, ProceduralMemory
from procmem.core.tasks import TASKS
from procmem.persistence.memory_file import load_memory, save_memory

GOLDEN_4 = (0.2060, 0.4349, 0.6892, 0.9717)
GOLDEN_3 = (0.2883, 0.6085, 0.9644)


@pytest.fixture
def paper() -> ProceduralMemory:
    """The paper's four tasks, each learned three times (docs/memory.md, worked example)."""
    mem = ProceduralMemory()
    for _ in range(3):
        for name, seq in TASKS.items():
            mem.learn(seq, name)
    return mem


def test_paper_sizes(paper: ProceduralMemory) -> None:
    assert (paper.n_executions, paper.n_procedures) == (15, 4)
    assert paper.names_ == list(TASKS)
    assert paper.demonstrations_ == [3, 3, 3, 3]
    np.testing.assert_allclose(paper.f3_.weights_[0][0][:4], [0.729, 0.81, 0.9, 1.0])


@pytest.mark.parametrize("name", list(TASKS))
def test_golden_activations(paper: ProceduralMemory, name: str) -> None:
    seq = TASKS[name]
    golden = GOLDEN_4 if len(seq) == 4 else GOLDEN_3
    for p in range(1, len(seq) + 1):
        got = paper.recognize(seq[:p])
        assert [c.name for c in got] == [name]  # every other node has T = 0
        assert round(got[0].activation, 4) == golden[p - 1]
        assert got[0].match == pytest.approx(0.9 ** (len(seq) - p))
        assert got[0].remaining == list(seq[p:])


@pytest.mark.parametrize("name", list(TASKS))
def test_readout_in_order(paper: ProceduralMemory, name: str) -> None:
    assert paper.recall(paper.names_.index(name)) == list(TASKS[name])


def test_noisy_cue(paper: ProceduralMemory) -> None:
    got = paper.recognize([("watering_pot", "grasp"), ("bottle", "move"), ("watering_pot", "tilt")])
    assert [c.name for c in got] == ["water-flower", "pour-bottle"]
    assert [round(c.activation, 4) for c in got] == [0.4603, 0.2289]
    assert [round(c.match, 4) for c in got] == [0.6011, 0.2989]


def test_unknown_and_empty_cues(paper: ProceduralMemory) -> None:
    assert paper.recognize([]) == []
    assert paper.recognize([("spaceship", "fly")]) == []
    assert paper.recognize([("bottle", "fly")]) == []
    mixed = paper.recognize([("spaceship", "fly"), ("toy", "grasp")])
    assert [c.name for c in mixed] == ["sort-toys"]
    assert paper.objects_ == ["watering_pot", "bottle", "toy", "bread", "toaster"]  # recall never grows F1


def test_repeats_get_duplicate_f2_nodes() -> None:
    mem = ProceduralMemory()
    seq = [("cup", "grasp"), ("cup", "move"), ("cup", "grasp"), ("cup", "move")]
    j = mem.learn(seq, "twice")
    assert mem.n_executions == 4
    assert mem.recall(j) == seq
    # a second procedure with one repeat reuses the duplicate nodes instead of adding more
    mem.learn([("cup", "grasp"), ("cup", "grasp")], "double")
    assert mem.n_executions == 4
    assert mem.recall(1) == [("cup", "grasp"), ("cup", "grasp")]
    assert mem.cue_nodes(seq) == [0, 1, 2, 3]  # recall also excludes nodes already in the cue
    best = mem.recognize(seq)[0]
    assert (best.name, round(best.activation, 4), best.remaining) == ("twice", 0.9717, [])
    assert mem.remaining(0, mem.cue_nodes(seq[:3])) == [("cup", "move")]


def test_f3_grows_with_f2_and_open_vocabulary() -> None:
    mem = ProceduralMemory()
    mem.learn([("a", "x"), ("b", "y")], "first")
    assert mem.f3_.weights_[0].shape == (1, 2)
    mem.learn([("c", "z"), ("a", "x")], "second")
    assert (mem.objects_, mem.actions_) == (["a", "b", "c"], ["x", "y", "z"])
    assert mem.f3_.weights_[0].shape == (2, 3)
    np.testing.assert_allclose(mem.f3_.weights_[0], [[0.9, 1.0, 0.0], [1.0, 0.0, 0.9]])
    assert mem.recall(0) == [("a", "x"), ("b", "y")]
    assert mem.recall(1) == [("c", "z"), ("a", "x")]


def test_ordered_mode_ranks_true_prefix_first() -> None:
    """Spec 3.3 caveat: mode A prefers the episode ending with the cue, mode B the true prefix."""
    start = [("a", "x"), ("b", "x"), ("c", "x"), ("d", "x")]
    end = [("c", "x"), ("d", "x"), ("a", "x"), ("b", "x")]
    results = {}
    for mode in ("seed", "ordered"):
        mem = ProceduralMemory(mode=mode)  # type: ignore[arg-type]
        mem.learn(start, "start")
        mem.learn(end, "end")
        results[mode] = [
            (c.name, round(c.activation, 3), round(c.match, 3)) for c in mem.recognize(start[:2])
        ]
    assert results["seed"] == [("end", 0.537, 1.0), ("start", 0.435, 0.81)]
    assert results["ordered"] == [("start", 0.488, 1.0), ("end", 0.4, 0.82)]


def test_consolidate_votes_and_reencodes_by_name() -> None:
    mem = ProceduralMemory()
    good = [("pot", "grasp"), ("pot", "move"), ("pot", "tilt")]
    noisy = [("pot", "grasp"), ("bottle", "move"), ("pot", "tilt")]
    j = mem.consolidate([noisy], "water")
    assert mem.recall(j) == noisy
    assert mem.consolidate([noisy, good, good], "water") == j
    assert mem.recall(j) == good
    assert (mem.n_procedures, mem.demonstrations_) == (1, [3])
    assert mem.recognize(good[:1])[0].activation == pytest.approx(0.81 / (0.1 + 0.81 + 0.9 + 1.0))


def test_forgetting_prunes_unused_executions() -> None:
    mem = ProceduralMemory(forgetting=True, delta=0.3, theta=0.05)
    mem.learn([("noise", "grasp")], "noise")
    for _ in range(6):
        mem.learn([("cup", "grasp"), ("cup", "move")], "cup")
    assert "noise" not in [mem._decode(i)[0] for i in range(mem.n_executions)]
    assert mem.n_executions == 2 and mem.recall(1) == [("cup", "grasp"), ("cup", "move")]
    assert mem.recall(0) == []  # its only step was forgotten
    off = ProceduralMemory()
    off.learn([("noise", "grasp")], "noise")
    for _ in range(6):
        off.learn([("cup", "grasp"), ("cup", "move")], "cup")
    assert off.n_executions == 3


def test_save_load_round_trip(paper: ProceduralMemory, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "memory.npz"
    save_memory(paper, path)
    back = load_memory(path)
    assert back.names_ == paper.names_ and back.objects_ == paper.objects_
    cue = TASKS["toast-bread"][:2]
    assert back.recognize(cue) == paper.recognize(cue)
    back.learn([("bread", "tilt")], "new")
    assert back.n_procedures == 5 and back.recall(4) == [("bread", "tilt")]
    (tmp_path / "junk.npz").write_bytes(b"junk")
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    for bad in ("junk.npz", "other.npz", "missing.npz"):
        with pytest.raises(ValueError, match="procmem memory file"):
            load_memory(tmp_path / bad)


def test_empty_demonstration_is_refused() -> None:
    with pytest.raises(ValueError, match="empty"):
        ProceduralMemory().learn([])


@pytest.mark.parametrize("params", [{}, {"vote": 3.0}, {"rho_f3": 0.7}])
def test_recall_caches_kept_by_learning_equal_a_rebuild(params: dict[str, float]) -> None:
    """``learn`` updates the F2-major copy of F3, the lengths and the counts in place (new nodes,
    new executions and changed templates alike): every score equals a memory rebuilt from arrays."""
    rng = np.random.default_rng(1)
    mem = ProceduralMemory(**params)  # type: ignore[arg-type]
    for i in range(120):
        seq = [(f"o{rng.integers(4)}", f"a{rng.integers(3)}") for _ in range(rng.integers(1, 5))]
        mem.learn(seq if i % 7 else seq[1:] or seq, f"t{rng.integers(3)}")
        fresh = ProceduralMemory.from_arrays(mem.to_arrays(), mem.get_params())
        cue = seq[: rng.integers(1, 4)]
        for mode in MODES:
            for a, b in zip(
                mem.scores(mem.cue_nodes(cue), mode), fresh.scores(fresh.cue_nodes(cue), mode), strict=True
            ):
                assert np.array_equal(a, b)
        assert mem.predict([cue]) == fresh.predict([cue]) and np.array_equal(mem.lengths(), fresh.lengths())


def test_f2_lookup_equals_the_resonance_search() -> None:
    """Vigilance 1 keeps every F2 node its exact code: the lookup picks the node the search would.

    A vigilance a hair below 1 admits exactly the same resonances but runs the search.
    """
    rng = np.random.default_rng(3)
    seqs = [
        [(f"o{rng.integers(6)}", f"a{rng.integers(3)}") for _ in range(rng.integers(1, 7))] for _ in range(40)
    ]
    fast, search = ProceduralMemory(), ProceduralMemory(rho_f2=(1 - 1e-9, 1 - 1e-9))
    for i, seq in enumerate(seqs):
        assert fast.learn(seq, f"t{i % 5}") == search.learn(seq, f"t{i % 5}")
    for a, b in zip(
        fast.f2_.weights_ + fast.f3_.weights_, search.f2_.weights_ + search.f3_.weights_, strict=True
    ):
        np.testing.assert_array_equal(a, b)
    cue = [*seqs[0][:2], ("o1", "a9"), ("o5", "a0")]
    assert fast.cue_nodes(cue) == search.cue_nodes(cue)
    assert fast.recognize(cue) == search.recognize(cue)


def test_prefix_mode_is_order_aware_and_length_neutral() -> None:
    """The cue meets each procedure's first steps; a long procedure is not punished for its length."""
    short = [("a", "x"), ("b", "x")]
    long = [("a", "x"), ("c", "x"), ("d", "x"), ("e", "x"), ("f", "x"), ("g", "x")]
    ends = [("c", "x"), ("d", "x"), ("a", "x")]
    mem = ProceduralMemory(mode="prefix", alpha_f3=10.0)
    for seq, name in ((short, "short"), (long, "long"), (ends, "ends")):
        mem.learn(seq, name)
    first = mem.recognize([("a", "x")])
    assert [c.name for c in first] == ["short", "long"]  # "ends" has a at step 3: not a prefix
    assert first[0].activation == first[1].activation and first[0].match == 1.0
    assert mem.recognize(long[:2])[0].name == "long"
    seed = ProceduralMemory()
    for seq, name in ((short, "short"), (long, "long"), (ends, "ends")):
        seed.learn(seq, name)
    # mode A: the long procedure comes last (length), the one ending with the cue before it (order)
    assert [c.name for c in seed.recognize([("a", "x")])] == ["short", "ends", "long"]


def test_horizon_prefers_a_procedure_that_ends_with_the_cue() -> None:
    done = [("a", "x"), ("b", "x")]
    more = [("a", "x"), ("b", "x"), ("c", "x")]
    for horizon, best in ((0, "more"), (1, "done")):
        mem = ProceduralMemory(mode="prefix", horizon=horizon)
        mem.learn(more, "more")
        mem.learn(done, "done")
        assert mem.recognize(done)[0].name == best  # horizon 0: a tie, the lower index


def test_pooled_readout_votes_by_name() -> None:
    """One close procedure of "stir" against three demonstrations of "pour" sharing the prefix."""
    stir = [("cup", "grasp"), ("spoon", "move")]
    pours = [[("cup", "grasp"), ("cup", "move"), ("cup", "tilt")], [("cup", "grasp"), ("cup", "tilt")]]
    for vote, best in ((None, "stir"), (10.0, "pour")):
        mem = ProceduralMemory(mode="prefix", alpha_f3=10.0, vote=vote)
        mem.learn(stir, "stir")
        for seq in (pours[0], pours[0], pours[1]):
            mem.learn(seq, "pour")
        assert mem.predict([[("cup", "grasp")]]) == [best]
    assert mem.demonstrations_ == [1, 2, 1]
    ranked = mem.recognize([("cup", "grasp")])
    assert [c.name for c in ranked] == ["pour", "pour", "stir"]  # the best-supported name's nodes first
    sharp = ProceduralMemory(mode="prefix", alpha_f3=10.0, vote=1000.0)
    sharp.learn(stir, "stir")
    sharp.learn(pours[0], "pour")
    sharp.learn(pours[0], "pour")
    assert sharp.predict([[("cup", "grasp"), ("spoon", "move")]]) == ["stir"]  # a near tie is not a tie


def test_pooled_learning_keeps_names_and_steps_apart() -> None:
    """With vote: identical sequences of two names are two nodes, and a shorter same-name episode
    that ends like a stored one no longer erases its first steps (the paper's learning does)."""
    seq = [("box", "reach"), ("box", "move"), ("box", "place")]
    for vote, nodes in ((None, 1), (3.0, 2)):
        mem = ProceduralMemory(vote=vote)
        mem.learn(seq, "stack")
        mem.learn(seq, "unstack")
        assert mem.n_procedures == nodes
    seed, pooled = ProceduralMemory(), ProceduralMemory(vote=3.0)
    for mem in (seed, pooled):
        mem.learn(seq, "arrange")
        mem.learn(seq[1:], "arrange")
    assert seed.n_procedures == 1 and seed.recall(0) == seq[1:]
    assert pooled.n_procedures == 2 and pooled.recall(0) == seq


def test_set_params_changes_recall_not_learning() -> None:
    data = [([("a", "x"), ("b", "x")], "ab"), ([("b", "x"), ("a", "x")], "ba"), ([("a", "x")], "ab")]
    later = ProceduralMemory(vote=10.0)
    for seq, name in data:
        later.learn(seq, name)
    later.set_params(mode="prefix", horizon=1, vote=3.0, threshold=0.5)
    fresh = ProceduralMemory(mode="prefix", horizon=1, vote=3.0, threshold=0.5)
    for seq, name in data:
        fresh.learn(seq, name)
    cue = [("a", "x"), ("b", "x")]
    assert later.recognize(cue) == fresh.recognize(cue) and later.get_params() == fresh.get_params()
    for bad in ({"tau": 0.2}, {"vote": None}, {"nonsense": 1}):
        with pytest.raises(ValueError):
            later.set_params(**bad)
    with pytest.raises(ValueError, match="mode"):
        later.set_params(mode="sideways")
    assert later.mode == "prefix"  # a refused change leaves the memory as it was
    assert ProceduralMemory().set_params(tau=0.2).tau == 0.2  # before learning anything goes


def test_readout_per_cue_length() -> None:
    """``readout[n - 1]`` sets the recall of n-execution cues; longer cues use the memory's own."""
    ab, ba = [("a", "x"), ("b", "x")], [("b", "x"), ("a", "x")]
    mem = ProceduralMemory(readout=[{"mode": "ordered"}, {"threshold": 0.4}], threshold=0.99)
    mem.learn(ab, "ab")
    mem.learn(ba, "ba")
    assert mem.recall_params(1)["mode"] == "ordered" and mem.recall_params(2)["mode"] == "seed"
    assert mem.recall_params(2)["threshold"] == 0.4 and mem.recall_params(7)["threshold"] == 0.99
    assert mem.predict([[("a", "x")]]) == ["ab"]  # order-aware on one execution
    assert mem.recognize([("a", "x")], mode="seed")[0].name == "ba"  # mode A: the one ending with a
    assert mem.predict([ab, ba]) == ["ab", "ba"]
    half = [("a", "x"), ("c", "x")]  # a label never seen: familiarity 0.5
    assert mem.familiarity(half) == 0.5 and mem.known(half)  # the threshold of its length
    mem.set_params(readout=None)  # recall only: allowed after learning
    assert mem.predict([[("a", "x")]]) == ["ba"] and not mem.known(half)
    for bad in ([{"tau": 0.2}], [{"mode": "sideways"}], [{"alpha_f3": 0.0}], {"mode": "seed"}):
        with pytest.raises(ValueError):
            ProceduralMemory(readout=bad)  # type: ignore[arg-type]


def test_alpha_f3_does_not_change_learning_at_full_vigilance() -> None:
    """At rho_f3 = 1 a sequence resonates only with nodes covering it, of which the smallest wins
    whatever alpha: so tune may treat alpha_f3 as a recall setting (``readout``)."""
    rng = np.random.default_rng(0)
    data = [
        (
            [(f"o{rng.integers(3)}", f"a{rng.integers(3)}") for _ in range(rng.integers(1, 6))],
            f"t{rng.integers(3)}",
        )
        for _ in range(60)
    ]
    for vote in (None, 3.0):
        a, b = ProceduralMemory(alpha_f3=0.1, vote=vote), ProceduralMemory(alpha_f3=100.0, vote=vote)
        for seq, name in data:
            assert a.learn(seq, name) == b.learn(seq, name)
        assert np.array_equal(a.f3_.weights_[0], b.f3_.weights_[0]) and a.names_ == b.names_


def test_set_params_of_the_f2_recall_vigilance_takes_effect() -> None:
    mem = ProceduralMemory()
    mem.learn([("a", "x"), ("b", "y")], "t")
    assert mem.cue_nodes([("a", "y")]) == [0]  # the nearest stored execution
    mem.set_params(rho_f2_recall=1.0)
    assert mem.cue_nodes([("a", "y")]) == []  # only stored executions count (no stale search)
    assert mem.cue_nodes([("a", "y")], 0.0) == [0]


def test_familiarity_and_known() -> None:
    mem = ProceduralMemory(mode="prefix", threshold=0.8)
    mem.learn([("cup", "grasp"), ("cup", "move"), ("cup", "tilt")], "pour")
    assert mem.familiarity([("cup", "grasp"), ("cup", "move")]) == 1.0 and mem.known([("cup", "grasp")])
    half = mem.familiarity([("cup", "grasp"), ("bread", "move")])  # a label never seen: half the cue
    assert half == 0.5 and not mem.known([("cup", "grasp"), ("bread", "move")])
    assert mem.familiarity([("cup", "tilt"), ("cup", "grasp")]) < 1.0  # known steps, wrong order
    assert mem.familiarity([]) == 0.0 and not mem.known([])
    assert not ProceduralMemory().known([("cup", "grasp")])  # nothing learned: no candidate
    with pytest.raises(ValueError, match="threshold"):
        ProceduralMemory(threshold=1.5)


@pytest.mark.parametrize("mode", MODES)
def test_a_whole_demonstration_must_end_where_the_procedure_ends(mode: str) -> None:
    """``complete``: a new task that starts like a known one but stops is familiar as a prefix,
    not as a whole demonstration (the match from both sides, as learning checks with ``vote``)."""
    pour = [("cup", "grasp"), ("cup", "move"), ("cup", "tilt"), ("cup", "place")]
    mem = ProceduralMemory(mode=mode, whole_threshold=0.9)  # type: ignore[arg-type]
    mem.learn(pour, "pour")
    mem.learn(pour[:1], "touch")
    start = pour[:2]
    assert mem.known(start) and (mode != "prefix" or mem.familiarity(start) == 1.0)
    assert mem.familiarity(pour, complete=True) == 1.0 and mem.known(pour, complete=True)
    assert mem.familiarity(pour[:1], complete=True) == 1.0  # the best two-way match: touch
    whole = mem.familiarity(start, complete=True)
    assert 0.3 < whole < 0.9 and not mem.known(start, complete=True)
    assert mode == "seed" or whole == 0.5  # two of pour's four steps
    t, m = mem.scores(mem.cue_nodes(start))
    t2, m2 = mem.scores(mem.cue_nodes(start), whole=True)
    assert np.array_equal(t, t2) and np.all(m2 <= m)  # the choice is the cue's as before
    assert mem.threshold_for(2) == 0.0 and mem.threshold_for(2, complete=True) == 0.9
    with pytest.raises(ValueError, match="whole_threshold"):
        ProceduralMemory(whole_threshold=-0.1)


def test_consolidate_keeps_episodes_when_asked() -> None:
    """``episodes``: every demonstration is its own procedure (what tune measures), no re-encoding."""
    good = [("pot", "grasp"), ("pot", "move"), ("pot", "tilt")]
    other = [("pot", "grasp"), ("pot", "tilt")]
    mem = ProceduralMemory(episodes=True, vote=3.0)
    assert mem.consolidate([good], "water") == 0
    assert mem.consolidate([good, other], "water") == 1
    assert mem.consolidate([good, other, good], "water") == 0
    assert (mem.n_procedures, mem.demonstrations_) == (2, [2, 1])
    assert [mem.recall(j) for j in range(2)] == [good, other]
