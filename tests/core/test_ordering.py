"""FrameOrder: replicas' results back in frame order, gaps skipped only when they cannot come."""

from __future__ import annotations

import random

import pytest

from procmem.core.ordering import FrameOrder


def interleavings(n_frames: int, replicas: int, seed: int) -> list[int]:
    """Each worker's frames in its own order, the workers interleaved at random."""
    rng = random.Random(seed)
    queues = [[s for s in range(n_frames) if s % replicas == k] for k in range(replicas)]
    out = []
    while any(queues):
        q = rng.choice([q for q in queues if q])
        out.append(q.pop(0))
    return out


@pytest.mark.parametrize("replicas", [1, 2, 3, 4])
@pytest.mark.parametrize("seed", range(5))
def test_any_interleaving_comes_out_in_frame_order(replicas: int, seed: int) -> None:
    order: FrameOrder[int] = FrameOrder(replicas)
    out = [x for seq in interleavings(50, replicas, seed) for x in order.push(seq, seq)]
    assert out == list(range(50))
    assert order.held == 0


def test_a_result_waits_for_an_earlier_frame_of_another_worker() -> None:
    order: FrameOrder[str] = FrameOrder(2)
    assert order.push(1, "b") == []
    assert order.held == 1
    assert order.push(0, "a") == ["a", "b"]


def test_a_frame_a_worker_passed_is_skipped() -> None:
    order: FrameOrder[int] = FrameOrder(2)
    assert order.push(1, 1) == [] and order.push(3, 3) == []  # frame 0 may still come from worker 0
    assert order.push(2, 2) == [1, 2, 3]  # worker 0 returned 2: it never had 0 (rejected)


def test_a_stream_may_begin_after_zero() -> None:
    order: FrameOrder[int] = FrameOrder(2)
    assert order.push(5, 5) == []
    assert order.push(6, 6) == [5, 6]


def test_without_waiting_nothing_is_held_and_late_results_are_dropped() -> None:
    order: FrameOrder[int] = FrameOrder(2, wait=False)
    assert order.push(1, 1) == [1]
    assert order.push(0, 0) == []
    assert order.push(3, 3) == [3]
    assert order.late == 1 and order.held == 0


def test_bad_replica_count() -> None:
    with pytest.raises(ValueError, match="replicas"):
        FrameOrder(0)
