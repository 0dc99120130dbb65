import dataclasses

import numpy as np

from procmem.adapters.hypotheses import segment_frame
from procmem.core.segment import SegmentParams, segment
from tests.core.scenes import QVGA, blocks_scene, qvga_frame, table_scene
from tests.validate import validate_message


def _iou(a, b):
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    inter = max(w, 0) * max(h, 0)
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


def test_objects_and_hand_of_a_known_scene_with_holes():
    bgr, depth, boxes = table_scene()
    depth.ravel()[::37] = 0.0  # ~3 % holes
    seg = segment(bgr, depth, QVGA)
    assert seg.status == "ok" and seg.plane is not None
    assert abs(seg.plane.d - 0.8) < 0.005
    assert len(seg.objects) == 2
    right, left = seg.objects  # largest first
    assert _iou(right.box, boxes["right"]) > 0.9 and _iou(left.box, boxes["left"]) > 0.9
    # the hand touches the right box: it must not eat it, nor be eaten by it
    assert right.area > 0.9 * boxes["right"][2] * boxes["right"][3]
    assert seg.hand is not None and _iou(seg.hand.box, boxes["hand"]) > 0.9
    assert 0.05 < left.height < 0.2 and left.patch.shape == (32, 32)
    assert abs(left.centroid[2] - depth[100:150, 60:100][depth[100:150, 60:100] > 0].mean()) < 0.01


def test_a_slab_lying_on_a_wider_dish_is_its_own_hypothesis():
    # bread on a dish: its visible front face rises 2.2 cm over a few pixels, under the height step
    dish = (0.0, 0.0, 0.08, 0.08, 0.0, 0.018)
    slab = (0.01, -0.01, 0.045, 0.04, 0.018, 0.04)
    bgr, depth, (dish_box, slab_box) = blocks_scene([dish, slab])
    msg, _ = segment_frame(qvga_frame(0, bgr, depth * 1000))
    assert len(msg.objects) == 2
    plate, bread = msg.objects  # largest first
    assert _iou(plate.box, dish_box) > 0.9 and _iou(bread.box, slab_box) > 0.9
    # heights: the dish above the table, the slab above the dish (its own 2.2 cm)
    assert 0.015 < plate.height < 0.025 and 0.018 < bread.height < 0.03
    # lifted off, the dish is one hypothesis with the same box
    bgr, depth, _ = blocks_scene([dish])
    alone = segment_frame(qvga_frame(0, bgr, depth * 1000))[0].objects
    assert len(alone) == 1 and alone[0].box == plate.box and alone[0].area > plate.area + bread.area


def test_bad_frames_get_a_status_not_an_exception():
    bgr, depth, _ = table_scene()
    blank = qvga_frame(0, bgr, np.zeros(depth.shape))
    msg, _ = segment_frame(blank)
    assert msg.status == "no_depth" and msg.objects == [] and msg.hand is None
    rng = np.random.default_rng(0)
    noise = qvga_frame(1, bgr, rng.integers(300, 3000, depth.shape))
    assert segment_frame(noise, SegmentParams(plane_threshold=0.002))[0].status == "no_plane"
    good = qvga_frame(2, bgr, depth * 1000)
    short = dataclasses.replace(good, depth=good.depth[:-2])
    assert segment_frame(short)[0].status == "size_mismatch"
    msg, _ = segment_frame(good)
    assert msg.status == "ok" and len(msg.objects) == 2 and msg.hand is not None
    for m in (msg, segment_frame(blank)[0]):
        validate_message(m)


def test_rgb_and_bgr_frames_agree_and_output_is_deterministic():
    bgr, depth, _ = table_scene()
    a = segment_frame(qvga_frame(0, bgr, depth * 1000))[0]
    rgb = dataclasses.replace(qvga_frame(0, bgr[..., ::-1], depth * 1000), color_encoding="rgb8")
    assert segment_frame(rgb)[0] == a == segment_frame(qvga_frame(0, bgr, depth * 1000))[0]


def test_component_statistics_match_opencvs():
    import cv2

    from procmem.core.regions import _components

    rng = np.random.default_rng(6)
    for _ in range(50):
        shape = tuple(int(v) for v in rng.integers(1, 60, 2))
        mask = (rng.random(shape) < rng.random()).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
        mine, mine_stats = _components(mask)
        assert np.array_equal(mine, labels) and np.array_equal(mine_stats[1:], stats[1:])
        assert mine_stats[0].tolist() == [0, 0, shape[1], shape[0], stats[0, 4]]


def test_a_carried_object_past_the_border_stays_a_floating_piece_at_the_border_goes():
    bgr, depth, boxes = table_scene()
    x, y, w, h = boxes["right"]  # lifted past the top border, still touching the hand
    depth[0:y, x : x + w] = depth[y, x]
    bgr[0:y, x : x + w] = bgr[y : y + 1, x : x + w]
    piece = (slice(20, 40), slice(296, 320))  # a bit of forearm, cut from the hand, at the border
    depth[piece] = depth[piece].mean() - 0.2
    bgr[piece] = (90, 90, 150)
    seg = segment(bgr, depth, QVGA)
    assert seg.hand is not None
    assert [_iou(o.box, [x, 0, w, y + h]) > 0.9 for o in seg.objects] == [True, False]
    assert not any(o.box[0] + o.box[2] > 290 and o.box[1] < 45 for o in seg.objects)


def test_region_statistics_of_a_known_bar():
    from procmem.core.plane import rays
    from procmem.core.regions import region

    rng = np.random.default_rng(2)
    depth = rng.uniform(0.7, 0.9, (240, 320)).astype(np.float32)
    h = rng.uniform(0.0, 0.1, (240, 320)).astype(np.float32)
    grey = rng.integers(0, 256, (240, 320), dtype=np.uint8)
    box = [100, 50, 40, 12]
    mask = np.zeros((12, 40), bool)
    mask[4:8, :] = True  # a horizontal bar: major axis at 0 degrees
    r = region(mask, box, int(mask.sum()), depth, h, grey, QVGA, base=0.01)
    sl = (slice(50, 62), slice(100, 140))
    xn, yn = rays(240, 320, QVGA)
    zs = depth[sl][mask].astype(np.float64)
    expected = [float(xn[sl][mask] @ zs) / len(zs), float(yn[sl][mask] @ zs) / len(zs), zs.mean()]
    np.testing.assert_allclose(r.centroid, expected, rtol=1e-6)
    assert r.height == float(h[sl][mask].max()) - 0.01
    assert r.angle == 0.0 and r.patch.shape == (32, 32)
    diagonal = region(np.eye(12, dtype=bool), [0, 0, 12, 12], 12, depth, h, grey, QVGA)
    assert abs(diagonal.angle - 45.0) < 1e-9  # y down: the main diagonal is at +45 degrees
