"""Nothing is learned from data that did not arrive (issue 13, failure 1): voting reports a
demonstration whose frames have a gap longer than ``--max-gap-s`` (seconds, from the stamps around
it), and the memory refuses to learn it, in its log and on ``procedure/refused``. Before, a
demonstration missing 459 of its frames was learned as a wrong procedure."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import pytest

from procmem.core.gaps import GapTracker
from procmem.persistence.store import MemoryStore
from procmem.services.memory import MemoryService
from procmem.services.pipeline import InProcessPipeline
from procmem.services.voting import VotingService
from procmem.wire import keys, messages
from tests.validate import validate_message

PERIOD_NS = 100_000_000  # 10 fps
STEPS = [("bottle", "grasp"), ("bottle", "move"), ("bottle", "tilt"), ("bottle", "put_down")]


def observation(seq: int, step: int) -> messages.Observation:
    obj, action = STEPS[step]
    return messages.Observation(
        seq=seq,
        stamp_ns=seq * PERIOD_NS,
        frame_id="cam",
        objects=[messages.ObjectLabel(label=obj, score=1.0, box=[0, 0, 4, 4])],
        action=action,
        action_score=1.0,
        target=0,
    )


def demonstration(missing: range) -> list[tuple[str, Any]]:
    """pour-bottle: 10 frames per step at 10 fps, between start and end marks, minus ``missing``."""
    frames = [observation(seq, seq // 10) for seq in range(40) if seq not in missing]
    start = messages.DemoControl(seq=0, stamp_ns=0, command="start", task="pour-bottle", frame_seq=-1)
    end = messages.DemoControl(
        seq=1, stamp_ns=40 * PERIOD_NS, command="end", task="pour-bottle", frame_seq=39
    )
    return [("demo/control", start), *[("observation", f) for f in frames], ("demo/control", end)]


def run(tmp_path: Path, missing: range) -> list[Any]:
    memory = MemoryService(MemoryStore(tmp_path / "m.sqlite3"))
    pipe = InProcessPipeline([VotingService(), memory])
    out = [p for key, msg in demonstration(missing) for p in pipe.feed(key, msg)]
    for p in out:
        validate_message(p.msg)
    assert memory.memory.n_procedures == sum(p.key == keys.PROCEDURE_LEARNED.suffix for p in out)
    return out


def test_a_short_gap_is_tolerated(tmp_path: Path) -> None:
    out = run(tmp_path, range(15, 16))  # one frame: 0.2 s between its neighbours
    assert [p.key for p in out if p.key.startswith("procedure")] == ["procedure/learned"]


def test_a_demonstration_with_a_long_gap_is_reported_and_not_learned(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING):
        out = run(tmp_path, range(12, 30))  # 18 frames: 1.9 s without frames
    gaps = [p.msg for p in out if p.key == keys.EXECUTION_GAPS.suffix]
    refused = [p.msg for p in out if p.key == keys.PROCEDURE_REFUSED.suffix]
    assert [(g.task, g.frames, round(g.longest_gap_s, 2)) for g in gaps] == [("pour-bottle", 18, 1.9)]
    assert [(r.task, r.frames, r.stamp_ns) for r in refused] == [("pour-bottle", 18, 40 * PERIOD_NS)]
    assert not [p for p in out if p.key == keys.PROCEDURE_LEARNED.suffix]
    assert "demonstration 'pour-bottle' not learned: 18 frames missing" in caplog.text


def test_the_tolerance_is_a_duration_from_the_stamps() -> None:
    slow = GapTracker(max_gap_s=0.25)
    for seq, stamp in ((0, 0), (2, 200_000_000)):  # one frame missing at 10 fps: 0.2 s
        slow.observe(seq, stamp)
    fast = GapTracker(max_gap_s=0.25)
    for seq, stamp in ((0, 0), (9, 300_000_000)):  # eight missing at 30 fps: 0.3 s
        fast.observe(seq, stamp)
    assert (slow.missing, fast.missing, fast.longest_s) == (0, 8, 0.3)
