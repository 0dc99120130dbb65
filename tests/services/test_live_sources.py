"""Live sources that behave like cameras (issue 13, failure 7): ``PROCMEM_SOURCE=sim:...`` used to
play one 5 s demonstration and then capture exited; a bad ``PROCMEM_SOURCE`` crash-looped capture
under ``procmem up`` for 60 s instead of one clear line."""

from __future__ import annotations

import itertools
import os
import subprocess

import pytest

from procmem.core.sim import SimConfig, Simulation
from procmem.services.sources import SimSource
from procmem.wire.messages import DemoControl, Frame
from tests.conftest import ROOT, free_port, procmem_cmd


def test_a_live_sim_source_keeps_producing_a_seeded_stream_of_demonstrations() -> None:
    source = SimSource("sort-toys:3", fps=30.0)
    one = len(Simulation(SimConfig(scenario="sort-toys", seed=3, fps=30.0)))
    items = list(itertools.islice(source.items(), 3 * one + 10))
    assert len(items) == 3 * one + 10
    offsets = [i.offset_ns or 0 for i in items]
    assert offsets == sorted(offsets)  # one camera: time only moves on
    marks = [m for i in items if isinstance(m := i.produce(), DemoControl)]
    assert [m.command for m in marks][:6] == ["start", "end"] * 3
    frames = [m for i in items if i.kind == "frame" and isinstance(m := i.produce(), Frame)]
    assert frames[0].color != frames[one].color  # the next demonstration is a new seed, not a repeat


@pytest.mark.slow
def test_a_bad_source_under_up_is_one_line_and_no_restart(tmp_path) -> None:  # type: ignore[no-untyped-def]
    env = {
        **os.environ,
        "PROCMEM_PORT": str(free_port()),
        "PROCMEM_SOURCE": "webcam",
        "PROCMEM_DB": str(tmp_path / "m.sqlite3"),
        "PROCMEM_LOG": "warning",
    }
    done = subprocess.run(procmem_cmd("up"), cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode != 0
    capture = [line for line in done.stdout.splitlines() if line.startswith("capture")]
    assert sum("invalid --source 'webcam'" in line for line in capture) == 1, done.stdout  # one line, once
    assert "capture exited with code 2" in capture and not any("restart" in line for line in capture), capture
