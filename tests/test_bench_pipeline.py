"""``procmem bench pipeline`` runs interleaved passes and reports every figure (speed is reported,
never asserted): the ratio per pair, the CPU breakdown, the overhead and the scaling model."""

from __future__ import annotations

import json
import os
import statistics
import subprocess

import pytest

from procmem.core.scaling import predict
from tests.conftest import ROOT, procmem_cmd

pytestmark = pytest.mark.slow

PROCESSES = {"replay", "router", "segmentation", "recognition", "voting", "memory"}


def test_the_bench_interleaves_passes_and_prints_the_breakdown_and_the_model() -> None:
    r = subprocess.run(
        procmem_cmd(
            *("bench", "pipeline", "--live-s", "0", "--sizes", "320x240", "--executions", "1"),
            *("--passes", "3", "--replicas", "1,2", "--compose", str(ROOT / "compose.yaml"), "--json"),
        ),
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr
    fig = json.loads(r.stdout)["sizes"]["320x240"]
    assert fig["passes"] == 3
    for series in ("pipeline_fps", "in_process_fps", "ratio", "outside_ms"):
        assert len(fig[series]) == 3 and all(v > 0 for v in fig[series])
    assert fig["ratio"] == pytest.approx(
        [p / b for p, b in zip(fig["pipeline_fps"], fig["in_process_fps"], strict=True)]
    )
    assert set(fig["cpu_ms_per_frame"]) == PROCESSES
    cpu = fig["cpu_ms_per_frame_passes"]
    assert fig["cpu_ms_per_frame"] == {n: statistics.median(v) for n, v in cpu.items()}
    assert set(fig["in_process_cpu_ms"]) == {"segmentation", "recognition", "decode"}
    assert set(fig["replicas"]) == {"1", "2"}
    for rep in fig["replicas"].values():
        assert len(rep["pipeline_fps"]) == len(rep["ratio"]) == 3 and rep["predicted_fps"] > 0
        assert set(rep["cpu_ms_per_frame"]) == PROCESSES  # replicas summed into their stage
    assert fig["replicas"]["1"]["pipeline_fps"] == fig["pipeline_fps"]
    here = predict(fig["cpu_ms_per_frame"], os.cpu_count() or 1, 1, {"segmentation": 2})
    assert fig["replicas"]["2"]["predicted_fps"] == pytest.approx(here.fps)
    model = fig["model"]
    assert set(model["predicted_ratio"]) == {"1", "2", "4"}
    here = predict(fig["cpu_ms_per_frame"], os.cpu_count() or 1)
    assert (model["predicted_fps"], model["limit"]) == (pytest.approx(here.fps), here.limit)
    assert {(row["cores"], row["hosts"], row["replicas"]) for row in model["table"]} == {
        (c, h, n) for c in (1, 2, 4, 8) for h in (1, 2) for n in (1, 2, 4)
    }


def test_the_bench_runs_two_cameras_through_one_router_and_reports_each() -> None:
    r = subprocess.run(
        procmem_cmd(
            *("bench", "pipeline", "--live-s", "5", "--sizes", "320x240", "--executions", "1"),
            *(
                "--passes",
                "2",
                "--replicas",
                "1",
                "--cameras",
                "2",
                "--compose",
                str(ROOT / "compose.yaml"),
                "--json",
            ),
        ),
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr
    results = json.loads(r.stdout)
    fig = results["sizes"]["320x240"]
    cams = fig["cameras"]
    assert cams["count"] == 2 and set(cams["camera_fps"]) == {"cam1", "cam2"}
    assert all(len(v) == 2 and min(v) > 0 for v in (cams["aggregate_fps"], *cams["camera_fps"].values()))
    assert cams["ratio"] == pytest.approx(
        [a / b for a, b in zip(cams["aggregate_fps"], fig["in_process_fps"], strict=True)]
    )
    assert set(cams["cpu_ms_per_frame"]) == PROCESSES  # the cameras' processes summed per stage
    every = {s: 2 for s in PROCESSES - {"replay", "router"}}
    here = predict(fig["cpu_ms_per_frame"], os.cpu_count() or 1, 1, every)
    assert cams["predicted_fps"] == pytest.approx(here.fps)
    live = results["live"]
    assert set(live["cameras"]) == {"cam1", "cam2"}
    for camera in live["cameras"].values():
        assert camera["observations"] > 0 and "stopped after" in camera["capture"]
        assert camera["observation_ms"]["p99"] >= camera["observation_ms"]["p50"] > 0
    assert live["observations"] == sum(c["observations"] for c in live["cameras"].values())
    assert {"cam1/segmentation", "cam2/segmentation", "cam1/capture", "cam2/capture"} <= set(live["rss_mb"])


def test_bad_sizes_and_passes_are_one_line() -> None:
    for flags in (("--sizes", "320by240"), ("--passes", "0"), ("--replicas", "0,2"), ("--cameras", "0")):
        r = subprocess.run(
            procmem_cmd("bench", "pipeline", *flags), capture_output=True, text=True, timeout=60
        )
        assert r.returncode == 2
        assert r.stderr.count("\n") == 1 and "error" in r.stderr, r.stderr
