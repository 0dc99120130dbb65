"""``procmem bench replay`` runs end to end (its figures are reported, never asserted)."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from tests.conftest import procmem_cmd

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds


def test_bench_replay_reports_every_figure() -> None:
    cmd = procmem_cmd("bench", "replay", "--frames", "5", "--latency-frames", "3", "--json")
    done = subprocess.run(
        cmd, capture_output=True, text=True, timeout=120, env={**os.environ, "PROCMEM_LOG": "warning"}
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert set(report["sizes"]) == {"320x240", "640x480"}
    for figures in report["sizes"].values():
        for mode in ("free", "lockstep_w1", "lockstep_w4"):
            assert figures[mode]["msgs_per_s"] > 0 and figures[mode]["mb_per_s"] > 0
        assert 0 < figures["latency"]["p50_ms"] <= figures["latency"]["p99_ms"]
