"""ProceduralMemory against emart-spec section 5 (golden numbers), readout, noise, repeats, growth."""

from __future__ import annotations

import numpy as np
import pytest

from procmem.core.emart import ProceduralMemory
from procmem.core.tasks import TASKS
from procmem.persistence.memory_file import load_memory, save_memory

GOLDEN_4 = (0.2060, 0.4349, 0.6892, 0.9717)
GOLDEN_3 = (0.2883, 0.6085, 0.9644)


@pytest.fixture
def paper() -> ProceduralMemory:
    """The paper's four tasks, each learned three times (spec section 5)."""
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
