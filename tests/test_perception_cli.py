"""procmem train / eval perception / eval plane / eval skin / bench perception, as processes."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.conftest import FIXTURES, procmem_cmd
from tests.core.scenes import QVGA, table_scene, tilted_normal
from tests.images import imread

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds


def procmem(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(procmem_cmd(*args), capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def sim_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sim") / "random-41.mcap"
    done = procmem(
        "sim", "--scenario", "random", "--seed", "41", "--fps", "10", "--colour-noise", "0",
        "--distractors", "2", "--executions", "4", "--out", str(path),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return path


def test_train_then_eval_perception_on_a_sim_recording(sim_recording: Path, tmp_path: Path) -> None:
    model = tmp_path / "model.npz"
    done = procmem("train", "--recordings", str(sim_recording), "--out", str(model), "--json")
    assert done.returncode == 0, done.stderr
    trained = json.loads(done.stdout)
    assert trained["recordings"] == 1 and trained["frames"] > 20
    assert sum(trained["object_samples"].values()) > 50
    done = procmem("eval", "perception", "--recordings", str(sim_recording), "--model", str(model), "--json")
    assert done.returncode == 0, done.stderr
    r = json.loads(done.stdout)
    assert r["frames"] == trained["frames"]
    assert r["actions"] == ["grasp", "move", "tilt", "put_down", "push_down", "idle"]
    assert np.asarray(r["action_confusion"]).sum() == r["frames"]
    assert np.asarray(r["object_confusion"]).sum() == r["counts"]["matched"]
    # on its own training frames the classifiers must fit: a check that labels line up
    assert r["object_accuracy"] > 0.9 and r["unoccluded_recall"] > 0.8 and r["action_accuracy"] > 0.9
    # training is deterministic: the same recordings give the same arrays
    again = tmp_path / "again.npz"
    done = procmem("train", "--recordings", str(sim_recording), "--out", str(again), "--action-trees", "100")
    assert done.returncode == 0, done.stderr
    with np.load(model) as a, np.load(again) as b:
        assert sorted(a.files) == sorted(b.files) and "actions_threshold" in a.files
        assert all(np.array_equal(a[k], b[k]) for k in a.files)
    for k in ("hypothesis_recall", "hypothesis_precision", "action_accuracy", "target_accuracy"):
        assert 0.0 <= r[k] <= 1.0
    text = procmem("eval", "perception", "--recordings", str(sim_recording), "--model", str(model))
    assert "action confusion" in text.stdout and "object_accuracy" in text.stdout


def test_perception_commands_fail_in_one_line(tmp_path: Path) -> None:
    for args in (
        ("train", "--recordings", str(tmp_path / "none-*.mcap"), "--out", str(tmp_path / "m.npz")),
        ("eval", "perception", "--recordings", str(tmp_path / "x.mcap"), "--model", str(tmp_path / "no.npz")),
        ("eval", "skin", "--data", str(tmp_path / "missing.txt")),
        ("eval", "plane", "--frames", str(tmp_path)),
    ):
        done = procmem(*args)
        assert done.returncode == 2, args
        assert done.stderr.count("\n") == 1 and done.stderr.startswith("procmem: error: "), done.stderr


def test_eval_skin_on_the_uci_subset(tmp_path: Path) -> None:
    out = tmp_path / "skin.npz"
    done = procmem(
        "eval", "skin", "--data", str(FIXTURES / "uci-skin-subset.txt"), "--json", "--write-model", str(out)
    )
    assert done.returncode == 0, done.stderr
    r = json.loads(done.stdout)
    assert r["pixels"]["test"] == 1350 and r["pixels"]["train"] == 3150
    assert r["rule"]["balanced_accuracy"] > 0.95
    assert r["histogram"]["balanced_accuracy"] > 0.85
    from procmem.persistence.models import load_skin

    assert load_skin(out).lut_.sum() > 0


def test_eval_plane_recovers_the_known_table_and_writes_overlays(tmp_path: Path) -> None:
    bgr, depth, _ = table_scene()
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "a_rgb.png"), bgr)
    cv2.imwrite(str(frames / "a_depth.png"), (depth * 5000).astype(np.uint16))
    out = tmp_path / "overlays"
    intr = ["--fx", str(QVGA.fx), "--fy", str(QVGA.fy), "--cx", str(QVGA.cx), "--cy", str(QVGA.cy)]
    done = procmem(
        "eval", "plane", "--frames", str(frames), "--depth-scale", "5000", *intr, "--out", str(out), "--json"
    )
    assert done.returncode == 0, done.stderr
    (row,) = json.loads(done.stdout)["frames"]
    assert row["status"] == "ok" and row["objects"] == 2 and row["hand"]
    assert np.allclose(row["normal"], tilted_normal(), atol=0.01) and abs(row["d"] - 0.8) < 0.01
    overlay = imread(row["overlay"])
    assert overlay is not None and overlay.shape == bgr.shape
    done = procmem("eval", "plane", "--frames", str(frames), "--out", str(out))
    assert done.returncode == 2 and "--fx" in done.stderr


def test_bench_perception_prints_both_stages(tmp_path: Path) -> None:
    done = procmem("bench", "perception", "--frames", "4", "--rounds", "1", "--size", "320x240", "--json")
    assert done.returncode == 0, done.stderr
    r = json.loads(done.stdout)["320x240"]
    assert set(r) == {"segmentation", "recognition"}
    assert all(v["frames"] == 4 and v["median_ms"] > 0 for v in r.values())


def test_a_reader_that_leaves_early_gets_no_traceback(sim_recording: Path) -> None:
    """``procmem eval perception ... | head -1``: the closed pipe ends the command quietly."""
    read, write = os.pipe()
    os.close(read)  # the reader has left before the command prints anything
    try:
        proc = subprocess.run(
            procmem_cmd("eval", "perception", "--recordings", str(sim_recording)),
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    finally:
        os.close(write)
    assert proc.returncode == 141 and proc.stderr == "", proc.stderr
