"""procmem train / eval perception / eval plane / eval skin / bench perception, as processes."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.conftest import FIXTURES, ROOT, procmem_cmd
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
        (
            "eval",
            "plane",
            str(tmp_path),
            "--color",
            "*.png",
            "--depth",
            "*.png",
            "--out",
            str(tmp_path / "o"),
        ),
    ):
        done = procmem(*args)
        assert done.returncode == 2, args
        assert done.stderr.count("\n") == 1 and done.stderr.startswith("procmem: error: "), done.stderr


def test_eval_skin_on_the_uci_subset_and_labelled_hrt1_pixels(tmp_path: Path) -> None:
    out = tmp_path / "skin.npz"
    masks = tmp_path / "masks"
    masks.mkdir()
    shutil.copy(ROOT / "labels/hrt1-skin/task_1/000012.png", masks)  # the fixture frame's labels
    done = procmem(
        "eval", "skin", "--data", str(FIXTURES / "uci-skin-subset.txt"), "--images", str(FIXTURES / "hrt1/task_1_4s/rgb"),
        "--masks", str(masks), "--held-out-images", str(FIXTURES / "hrt1/task_1_4s/rgb"), "--held-out-masks", str(masks),
        "--within-rule", "--json", "--write-model", str(out),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    r = json.loads(done.stdout)
    assert r["pixels"]["data"] == 1350 and r["pixels"]["images"] > 200_000
    assert (
        r["data"]["rule"]["balanced_accuracy"] > 0.95 and r["data"]["histogram"]["balanced_accuracy"] > 0.85
    )
    # the YCrCb box takes the cream tabletop for skin; the histogram, taught real skin, does not
    rule, hist = r["images"]["rule"], r["images"]["histogram"]
    assert rule["true_negative_rate"] < 0.9 < hist["true_negative_rate"] and hist["true_positive_rate"] > 0.8
    from procmem.persistence.models import load_skin

    model = load_skin(out)
    assert model.lut_.sum() > 0 and model.within_rule
    done = procmem("eval", "skin", "--images", str(FIXTURES / "hrt1/task_1_4s/rgb"))
    assert done.returncode == 2 and "together" in done.stderr and done.stderr.count("\n") == 1


def test_eval_plane_recovers_the_known_table_and_writes_overlays(tmp_path: Path) -> None:
    bgr, depth, boxes = table_scene()
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "a_rgb.png"), bgr)
    cv2.imwrite(str(frames / "a_depth.png"), (depth * 5000).astype(np.uint16))
    cv2.imwrite(str(frames / "a_mask.png"), np.zeros(depth.shape, np.uint8))
    x, y, w, h = boxes["hand"]
    truth = tmp_path / "truth.json"
    truth.write_text(
        json.dumps({"frames": {"a_rgb": {"table": [[10, 230]], "objects": 2, "hand": [x, y, w, h]}}})
    )
    out = tmp_path / "overlays"
    intr = ["--fx", str(QVGA.fx), "--fy", str(QVGA.fy), "--cx", str(QVGA.cx), "--cy", str(QVGA.cy)]
    globs = ["--color", "*_rgb.png", "--depth", "*_depth.png", "--depth-scale", "5000", *intr]
    args = [*globs, "--mask", "*_mask.png", "--truth", str(truth), "--out", str(out)]
    done = procmem("eval", "plane", str(frames), *args, "--json")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    (row,) = report["frames"]
    assert row["status"] == "ok" and row["objects"] == 2 and row["true_objects"] == 2
    assert row["table"] is True and row["hand_verdict"] == "hit" and row["iou"] == 0.0
    assert np.allclose(row["plane"][:3], tilted_normal(), atol=0.01) and abs(row["plane"][3] - 0.8) < 0.01
    assert report["summary"]["table"] == [1, 1] and report["summary"]["hand_found"] == [1, 1]
    overlay = imread(row["overlay"])
    assert overlay is not None and overlay.shape == bgr.shape and Path(row["overlay"]).parent == out
    done = procmem("eval", "plane", str(frames), *args, "--hand-free")
    assert done.returncode == 0 and "hand_where_none: 1/1" in done.stdout, done.stdout
    for bad, says in (
        (["--fx", "1"], "give --fy --cx --cy or --camera"),
        (["--mask", "nothing*.png"], "matches no file"),
        (["--truth", str(frames / "a_rgb.png")], "--truth"),
    ):
        done = procmem("eval", "plane", str(frames), "--color", "*_rgb.png", "--depth", "*_depth.png",
                       "--depth-scale", "5000", *(intr if bad[0] != "--fx" else bad), *(bad if bad[0] != "--fx" else []),
                       "--out", str(out))  # fmt: skip
        assert done.returncode == 2 and says in done.stderr and done.stderr.count("\n") == 1, done.stderr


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
