"""``procmem bench interop`` runs and reports every figure (speed is reported, never asserted)."""

from __future__ import annotations

import json
import subprocess

from tests.conftest import procmem_cmd


def test_the_benchmark_reports_each_cost_and_its_ratio_to_decoding() -> None:
    r = subprocess.run(
        procmem_cmd("bench", "interop", "--frames", "3", "--size", "320x240", "--json"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)["320x240"]
    assert set(got) == {
        "decode_ms",
        "twins_ms",
        "ros2_encode_ms",
        "ros2_decode_ms",
        "twins_ratio",
        "ros2_encode_ratio",
        "ros2_decode_ratio",
    }
    assert all(v > 0 for v in got.values())
