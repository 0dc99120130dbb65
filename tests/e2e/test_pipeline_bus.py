"""The processes on the bus agree with the same services in one process, and replay is repeatable."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import pytest

from procmem.bus import Bus, Inbox
from procmem.core.tasks import TASKS
from procmem.persistence.models import load_model
from procmem.persistence.store import MemoryStore
from procmem.recording.reader import open_recording
from procmem.recording.replay import ReplayOptions, replay
from procmem.services.memory import MemoryService
from procmem.services.pipeline import InProcessPipeline
from procmem.services.recognition import RecognitionService
from procmem.services.segmentation import SegmentationService
from procmem.services.voting import VotingService
from procmem.wire import codec
from tests.e2e.conftest import Pipeline, launched, recording

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds

OUTPUTS = ("hypotheses", "observation", "execution", "execution/demo", "task/recognized", "procedure/learned")
FILES = ["train/pour-bottle-1.mcap", "cue/pour-bottle-cue2.mcap"]
DEMONSTRATIONS = {task: f"train/{task}-1.mcap" for task in TASKS}
"""The first bundled demonstration of each task (11 of the 12 come out exact: docs/voting.md)."""


def bus_outputs(pipeline: Pipeline, files: list[str], window: int) -> dict[str, list[bytes]]:
    """Replay ``files`` in lockstep; every payload published on the output keys, per key, in order."""
    out: dict[str, list[bytes]] = {k: [] for k in OUTPUTS}
    with Bus(pipeline.cfg, "e2e") as bus:
        inbox = Inbox()
        bus.subscribe([bus.key(k) for k in OUTPUTS], inbox)
        opts = ReplayOptions(rate=0.0, lockstep=True, window=window, keys=("frame", "demo/control"))
        for name in files:
            replay(bus, [recording(name)], opts)
        # lockstep returned on memory's last ack; every output it and the stages before it caused
        # was published before that ack, at the same priority, so it is in the inbox already
        while (item := inbox.get(timeout=0.0)) is not None:
            out[item[0].removeprefix(bus.key(""))].append(item[1])
    return out


def in_process_outputs(files: list[str]) -> dict[str, list[Any]]:
    """The same recordings through the same services, called directly in this process."""
    out: dict[str, list[Any]] = {k: [] for k in OUTPUTS}
    with tempfile.TemporaryDirectory() as tmp:
        services = [
            SegmentationService(),
            RecognitionService(load_model()),
            VotingService(),
            MemoryService(MemoryStore(Path(tmp) / "m.sqlite3")),
        ]
        pipe = InProcessPipeline(services)
        for name in files:
            rec = open_recording(recording(name))
            for m in rec.messages():
                suffix = m.key.split("/", 2)[2]
                if suffix in ("frame", "demo/control"):
                    for p in pipe.feed(suffix, codec.decode(m.payload, m.encoding)):
                        out[p.key].append(p.msg)
        pipe.close()
    return out


def test_the_processes_on_the_bus_and_the_services_in_one_process_agree(pipeline: Pipeline) -> None:
    first = bus_outputs(pipeline, FILES, window=4)
    expected = in_process_outputs(FILES)
    decoded = {k: [codec.decode(p) for p in v] for k, v in first.items()}
    assert [len(v) for v in decoded.values()] == [len(v) for v in expected.values()]
    for key in OUTPUTS:
        assert decoded[key] == expected[key], key
    assert decoded["execution"] and decoded["procedure/learned"] and decoded["task/recognized"]


def test_a_replayed_demonstration_gives_exactly_the_papers_executions(pipeline: Pipeline) -> None:
    """Issue 5's "done when": frames in, the task's execution list out on the execution key."""
    for task, name in DEMONSTRATIONS.items():
        executions = [codec.decode(p) for p in bus_outputs(pipeline, [name], window=8)["execution"]]
        assert [(e.object, e.action) for e in executions] == list(TASKS[task]), name
        assert all(e.first_seq <= e.last_seq and e.vote_share > 0.5 for e in executions)


def test_two_lockstep_replays_give_byte_identical_outputs(tmp_path: Path) -> None:
    """Fresh pipelines, the same recordings, windows 1 and 8: the same bytes on every key."""
    files = ["train/sort-toys-1.mcap", "cue/sort-toys-cue2.mcap"]
    runs = []
    for window in (1, 8):
        with launched(tmp_path / f"w{window}") as fresh:
            runs.append(bus_outputs(fresh, files, window=window))
    assert runs[0] == runs[1]
    assert len(runs[0]["observation"]) > 0 and runs[0]["execution"] and len(runs[0]["procedure/learned"]) == 1
