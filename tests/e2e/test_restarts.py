"""Restarts are normal (issue 13, failures 3 and 4): SIGKILL any one service, or the router, in the
middle of a lockstep replay; the launcher restarts it, the replay resumes and finishes, and the
outputs are byte-identical to the same services run in one process.

On the main branch before this work, a SIGKILLed memory came back counting from 0 while voting's
counter kept growing, and lockstep stalled (``no ack from memory``); a router SIGKILL lost the
frames in flight and the replay failed after its stall timeout.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import pytest

from procmem.bus import Bus
from procmem.recording.reader import open_recording
from procmem.recording.recorder import record
from procmem.recording.replay import ReplayOptions, replay
from procmem.wire import codec, keys
from tests.e2e.conftest import Pipeline, launched, recording
from tests.e2e.test_pipeline_bus import OUTPUTS, in_process_outputs

FILES = ["train/pour-bottle-1.mcap", "train/pour-bottle-2.mcap", "cue/pour-bottle-cue2.mcap"]
KILL_AT = 30
"""The kill lands once memory has acknowledged this frame of the second file (mid-demonstration)."""
STALL_S = 30.0


@pytest.fixture(scope="module")
def expected() -> dict[str, list[bytes]]:
    return {k: [codec.encode(m)[0] for m in v] for k, v in in_process_outputs(FILES).items()}


def recorded(path: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {k: [] for k in OUTPUTS}
    for msg in open_recording(path).messages():
        out[msg.key.split("/", 2)[2]].append(msg.payload)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("victim", [*keys.SERVICES, "router"])
def test_a_sigkill_mid_replay_is_survived_with_identical_outputs(
    victim: str, tmp_path: Path, expected: dict[str, list[bytes]]
) -> None:
    with launched(tmp_path / "pipeline") as pipeline:
        got = outputs_through_a_kill(pipeline, victim, tmp_path / "outputs.mcap")
    for key in OUTPUTS:
        assert [codec.decode(m) for m in got[key]] == [codec.decode(m) for m in expected[key]], key
    assert got == expected


def outputs_through_a_kill(pipeline: Pipeline, victim: str, out: Path) -> dict[str, list[bytes]]:
    """Replay FILES in lockstep, SIGKILL ``victim`` at KILL_AT of the second file, wait for the
    replay to finish (the launcher restarts the victim); every output recorded, per key."""
    with Bus(pipeline.cfg, "test") as bus:
        files_started: list[int] = []
        due = threading.Event()
        seen = threading.Condition()
        latest: list[Any] = []

        def on_ack(sample: Any) -> None:
            ack = codec.decode(sample.payload.to_bytes())
            with seen:
                latest[:] = [ack]
                seen.notify_all()
            if len(files_started) == 2 and ack.frame_seq >= KILL_AT:
                due.set()

        assert bus.session is not None
        bus.session.declare_subscriber(keys.ack_key("default", "memory"), on_ack)
        stop_recording = threading.Event()
        recorder = threading.Thread(
            target=record, args=(bus, out, stop_recording, [bus.key(k) for k in OUTPUTS]), daemon=True
        )
        recorder.start()
        errors: list[BaseException] = []

        def play() -> None:
            opts = ReplayOptions(
                rate=0.0, lockstep=True, window=4, keys=("frame", "demo/control"), stall_timeout_s=STALL_S
            )
            try:
                with Bus(pipeline.cfg, "replay") as player:
                    for name in FILES:
                        files_started.append(1)
                        replay(player, [recording(name)], opts)
            except BaseException as exc:  # reported by the test thread
                errors.append(exc)

        player = threading.Thread(target=play, daemon=True)
        player.start()
        assert due.wait(120), "the replay never reached the kill point"
        before = pipeline.launcher.status()[victim]
        pipeline.launcher.procs[victim].kill()
        player.join(240)
        assert not player.is_alive(), "the replay did not finish"
        assert not errors, errors[0]
        after = pipeline.launcher.status()[victim]
        assert after.restarts == before.restarts + 1 and after.pid != before.pid
        # memory publishes its outputs before its ack, so once this session has its last ack it
        # has every output too
        (last,) = [r for r in bus.query(keys.ack_key("default", "memory"))]
        with seen:
            assert seen.wait_for(lambda: latest == [last], 30)
        stop_recording.set()
        recorder.join(30)
    return recorded(out)
