"""Segmentation replicas (``procmem up --scale segmentation=2``): the frames are shared between
the replicas, recognition restores frame order, and the outputs are byte-identical to one
segmentation in one process; a replica SIGKILLed mid-replay loses nothing (the launcher restarts
it, lockstep plays the file again)."""

from __future__ import annotations

from pathlib import Path

import pytest

from procmem.bus import Bus
from procmem.wire import codec, keys
from procmem.wire.messages import Ack
from tests.e2e.conftest import launched
from tests.e2e.test_pipeline_bus import FILES, OUTPUTS, bus_outputs, in_process_outputs
from tests.e2e.test_restarts import FILES as KILL_FILES
from tests.e2e.test_restarts import outputs_through_a_kill

pytestmark = pytest.mark.slow  # every test here starts processes

REPLICAS = 2
UNORDERED = "hypotheses"
"""The replicas publish their hypotheses as they finish them; everything after recognition is in order."""


def same_outputs(got: dict[str, list[bytes]], expected: dict[str, list[bytes]]) -> None:
    """Every output key in the same order, the replicas' hypotheses as the same set."""
    for key in OUTPUTS:
        if key == UNORDERED:
            assert sorted(got[key]) == sorted(expected[key]), key
        else:
            assert [codec.decode(m) for m in got[key]] == [codec.decode(m) for m in expected[key]], key
            assert got[key] == expected[key], key


def test_two_replicas_share_the_frames_and_give_the_outputs_of_one(tmp_path: Path) -> None:
    expected = {k: [codec.encode(m)[0] for m in v] for k, v in in_process_outputs(FILES).items()}
    with launched(tmp_path, scale={"segmentation": REPLICAS}) as pipeline:
        names = set(pipeline.launcher.status())
        assert {keys.replica_name("segmentation", k) for k in (1, 2)} <= names
        assert "segmentation" not in names
        got = bus_outputs(pipeline, FILES, window=8)
        with Bus(pipeline.cfg, "test") as bus:
            replicas = [keys.replica_name("segmentation", k) for k in range(1, REPLICAS + 1)]
            lasts = [a for r in replicas for a in bus.query(keys.ack_key("default", r)) if isinstance(a, Ack)]
            alive = bus.alive_services()
    same_outputs(got, expected)
    # each replica acknowledges under its own name: replica K took the frames with seq % 2 == K - 1
    assert [(a.service, a.frame_seq % REPLICAS) for a in lasts] == [(r, k) for k, r in enumerate(replicas)]
    assert set(replicas) <= alive


def test_a_replica_killed_mid_replay_loses_nothing(tmp_path: Path) -> None:
    expected = {k: [codec.encode(m)[0] for m in v] for k, v in in_process_outputs(KILL_FILES).items()}
    with launched(tmp_path / "pipeline", scale={"segmentation": REPLICAS}) as pipeline:
        got = outputs_through_a_kill(pipeline, keys.replica_name("segmentation", 2), tmp_path / "out.mcap")
    same_outputs(got, expected)
