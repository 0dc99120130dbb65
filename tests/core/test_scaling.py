"""The scaling model: per-process and per-host bounds, placement, replicas."""

from __future__ import annotations

import math

import pytest

from procmem.core.scaling import place, predict, processes, replicas_needed

COSTS = {"replay": 1.0, "router": 0.5, "segmentation": 5.0, "recognition": 1.5, "voting": 0.5, "memory": 0.5}
"""9 ms per frame in all, segmentation the heaviest stage."""


def test_one_core_is_bound_by_the_total_cpu() -> None:
    got = predict(COSTS, cores=1)
    assert got.limit == "cores"
    assert got.fps == pytest.approx(1000 / 9.0)


def test_enough_cores_leave_the_heaviest_stage_as_the_limit() -> None:
    got = predict(COSTS, cores=8)
    assert got.limit == "segmentation"
    assert got.fps == pytest.approx(1000 / 5.0)


def test_two_cores_bound_by_the_cores_and_by_segmentation_alike() -> None:
    got = predict(COSTS, cores=2)
    assert got.fps == pytest.approx(min(2000 / 9.0, 1000 / 5.0))
    assert got.limit == "segmentation"


def test_replicas_split_a_stage_and_move_the_limit() -> None:
    one = predict(COSTS, cores=8)
    two = predict(COSTS, cores=8, replicas={"segmentation": 2})
    assert two.fps == pytest.approx(1000 / 2.5)
    assert two.fps > one.fps
    assert two.limit == "segmentation"
    four = predict(COSTS, cores=8, replicas={"segmentation": 4})
    assert four.limit == "recognition"
    assert four.fps == pytest.approx(1000 / 1.5)


def test_hosts_add_cores_but_each_host_carries_what_is_placed_on_it() -> None:
    got = predict(COSTS, cores=1, hosts=2, replicas={"segmentation": 2})
    loads = sorted(got.host_load_ms())
    assert sum(loads) == pytest.approx(9.0)
    assert loads == pytest.approx([4.5, 4.5])  # 2.5 + 1.0 + 0.5 + 0.5 on each side, or its equal
    assert got.limit == "cores"
    assert got.fps == pytest.approx(1000 / 4.5)


def test_a_process_is_never_split_across_hosts() -> None:
    got = predict(COSTS, cores=1, hosts=3)
    assert got.fps == pytest.approx(1000 / 5.0)
    assert got.limit in ("segmentation", "cores")
    assert max(got.host_load_ms()) == pytest.approx(5.0)


def test_placement_keeps_every_process_once() -> None:
    procs = processes(COSTS, {"segmentation": 3})
    hosts = place(procs, 2)
    assert sorted((p.stage, p.replica) for host in hosts for p in host) == sorted(
        (p.stage, p.replica) for p in procs
    )
    assert len([p for p in procs if p.stage == "segmentation"]) == 3
    assert all(p.cpu_ms == pytest.approx(5.0 / 3) for p in procs if p.stage == "segmentation")


def test_replicas_needed_stops_where_the_next_replica_buys_nothing() -> None:
    assert replicas_needed(COSTS, "segmentation", cores=8) == 4  # then recognition limits
    assert replicas_needed(COSTS, "segmentation", cores=1) == 1  # one core: only the total counts
    assert replicas_needed(COSTS, "segmentation", cores=2) == 2


def test_free_stages_and_bad_arguments() -> None:
    assert math.isinf(predict({"a": 0.0}, cores=1).fps)
    with pytest.raises(ValueError, match="cores"):
        predict(COSTS, cores=0)
    with pytest.raises(ValueError, match="hosts"):
        predict(COSTS, cores=1, hosts=0)
    with pytest.raises(ValueError, match="replicas"):
        predict(COSTS, cores=1, replicas={"segmentation": 0})
    with pytest.raises(ValueError, match="CPU"):
        predict({"a": -1.0}, cores=1)
