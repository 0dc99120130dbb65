"""The hand is the end of an arm entering the view and reaching into the table's space: not a
skin-coloured object on the table, not a box cut off by the border, not a face above it; found
on real HRT1 frames (dark skin, a bright window) and on none of the real hand-free fixtures
(those two with the bundled skin model, ``--skin histogram``)."""

from __future__ import annotations

import json

import cv2
import numpy as np

from procmem.core.plane import Intrinsics
from procmem.core.segment import segment
from procmem.persistence.models import DEFAULT_SKIN, load_skin
from tests.conftest import FIXTURES, ROOT
from tests.core.scenes import QVGA, SKIN_BGR, plane_depth, table_scene, tilted_normal
from tests.core.test_table import HRT1_CAMERA, hrt1
from tests.images import imread

HIT = 0.5
"""Share of the smaller box that a hand box must share with the labelled one."""


def shared(a: list[int], b: list[int]) -> float:
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return max(w, 0) * max(h, 0) / min(a[2] * a[3], b[2] * b[3])


def without_arm() -> tuple[np.ndarray, np.ndarray]:
    bgr, depth, _ = table_scene(arm=False)
    return bgr, depth


def _table(shape: tuple[int, int]) -> np.ndarray:
    return plane_depth(tilted_normal(), 0.8, shape)


def test_an_arm_crossing_the_border_is_the_hand_and_its_end_is_the_hypothesis() -> None:
    bgr, depth, boxes = table_scene()
    seg = segment(bgr, depth, QVGA)
    assert seg.hand is not None and shared(seg.hand.box, boxes["hand"]) > 0.9
    assert seg.hand.box[2] < boxes["arm"][2]  # the hand end, not the whole forearm


def test_a_skin_coloured_box_on_the_table_is_an_object_not_a_hand() -> None:
    bgr, depth = without_arm()
    table = _table(depth.shape)
    x, y, w, h = 200, 120, 40, 40
    depth[y : y + h, x : x + w] = table[y + h - 1, x : x + w].mean() - 0.06
    bgr[y : y + h, x : x + w] = SKIN_BGR
    seg = segment(bgr, depth, QVGA)
    assert seg.hand is None
    assert any(shared(o.box, [x, y, w, h]) > 0.9 for o in seg.objects)


def test_a_box_cut_off_by_the_border_is_wider_than_an_arm() -> None:
    bgr, depth = without_arm()
    table = _table(depth.shape)
    x, y, w, h = 120, 0, 110, 50  # about 40 cm wide at its depth
    depth[y : y + h, x : x + w] = table[h, x : x + w].mean() - 0.1
    bgr[y : y + h, x : x + w] = SKIN_BGR
    seg = segment(bgr, depth, QVGA)
    assert seg.hand is None
    assert not any(shared(o.box, [x, y, w, h]) > 0.5 for o in seg.objects)  # partly out of view


def test_a_face_above_the_table_is_not_a_hand() -> None:
    """Skin on a body entering from the top, 0.7 m above the tabletop (above any object)."""
    bgr, depth = without_arm()
    table = _table(depth.shape)
    x, y, w, h = 140, 0, 36, 40
    depth[y : y + h, x : x + w] = table[y : y + h, x : x + w] * 0.125  # h = d (1 - z / z_table)
    bgr[y : y + h, x : x + w] = SKIN_BGR
    seg = segment(bgr, depth, QVGA)
    assert seg.hand is None


def test_the_hrt1_hand_is_found_on_the_labelled_hand() -> None:
    """Four frames of a dark-skinned arm reaching, grasping, lifting and carrying against a bright
    window; the boxes are labels/hrt1-task_1.json's (drawn by eye)."""
    truth = json.loads((ROOT / "labels" / "hrt1-task_1.json").read_text())["frames"]
    for name in ("000003", "000012", "000026", "000031"):
        bgr, depth, gravity = hrt1(name)
        seg = segment(bgr, depth, HRT1_CAMERA, skin=load_skin(DEFAULT_SKIN), gravity=gravity)
        assert seg.hand is not None, name
        assert shared(seg.hand.box, truth[f"rgb/{name}"]["hand"]) >= HIT, (name, seg.hand.box)


def test_no_hand_in_the_real_hand_free_frames() -> None:
    tum = FIXTURES / "tum"
    frames = [
        (tum / "rgb/1311868164.363181.png", tum / "depth/1311868164.373557.png", 5000.0, Intrinsics(520.9, 521.0, 325.1, 249.7)),
        (tum / "rgb/1311868164.399026.png", tum / "depth/1311868164.407784.png", 5000.0, Intrinsics(520.9, 521.0, 325.1, 249.7)),
        (
            FIXTURES / "pcl/milk_cartoon_all_small_clorox_rgb.png",
            FIXTURES / "pcl/milk_cartoon_all_small_clorox_depth.png",
            1000.0,
            Intrinsics(525.0, 525.0, 319.5, 239.5),
        ),
    ]  # fmt: skip
    for colour, depth_path, scale, intr in frames:
        bgr = imread(colour)
        depth = imread(depth_path, cv2.IMREAD_UNCHANGED).astype(np.float32) / scale
        seg = segment(bgr, depth, intr, skin=load_skin(DEFAULT_SKIN))
        assert seg.status == "ok" and seg.hand is None, colour.name
