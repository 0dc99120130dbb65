"""``procmem record --foxglove``: a live recording carries the same twins an export would make."""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import pytest
from mcap.reader import make_reader

from procmem.bus import Bus, BusConfig, wait_for
from procmem.recording.replay import ReplayOptions, replay
from tests.conftest import Router, procmem_cmd
from tests.interop.runs import pipeline_run
from tests.recording.test_record import ENV, readable

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds


def messages(path: Path, twins: bool) -> list[tuple[str, int, bytes]]:
    """(topic, log time, payload) of the twin channels (or of the originals), sorted."""
    with open(path, "rb") as stream:
        return sorted(
            (c.topic, m.log_time, m.data)
            for _, c, m in make_reader(stream).iter_messages()
            if ("zenoh_key" not in c.metadata) == twins
        )


def test_record_foxglove_writes_the_twins_an_export_makes(router: Router, tmp_path: Path) -> None:
    run = pipeline_run(tmp_path / "run.mcap", ("cue/pour-bottle-cue2.mcap",))
    path, exported = tmp_path / "live.mcap", tmp_path / "live-exported.mcap"
    cfg = BusConfig(connect=(router.endpoint,))
    cmd = procmem_cmd("record", "-o", str(path), "-e", router.endpoint, "--foxglove")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        with Bus(cfg, "pub") as bus:
            assert wait_for(lambda: "record" in bus.alive_services(0.5), 15.0), proc.stderr
            stats = replay(bus, [run], ReplayOptions(rate=0.0))
            assert wait_for(lambda: len(readable(path)) == stats.messages, 30.0)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Foxglove twins: " in out and "no twins" not in out
    r = subprocess.run(
        procmem_cmd("export", "foxglove", str(path), "-o", str(exported)), capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    recorded_twins = messages(path, twins=True)
    assert {t for t, _, _ in recorded_twins} >= {
        "/procmem/default/color",
        "/procmem/default/hypotheses",
        "/procmem/default/log",
    }
    assert recorded_twins == messages(exported, twins=True)
    assert messages(path, twins=False) == messages(exported, twins=False)
