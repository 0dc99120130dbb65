import numpy as np

from procmem import messages
from procmem.core.actions import EXTRA, ActionTracker, box_overlap, select_target

PATCH = bytes(1024)
PLANE = [0.0, -1.0, 0.0, 0.5]  # table 0.5 m below the camera; "up" is -y


def hyp(box, centroid, height=0.05, angle=0.0):
    return messages.Hypothesis(
        box=box, area=box[2] * box[3], centroid=centroid, height=height, angle=angle, patch=PATCH
    )


def frame(seq, hand_centroid, objects=(), stamp_ns=None):
    hand = hyp([100, 100, 20, 20], list(hand_centroid)) if hand_centroid is not None else None
    return messages.Hypotheses(
        seq=seq,
        stamp_ns=seq * 100_000_000 if stamp_ns is None else stamp_ns,
        frame_id="cam",
        width=320,
        height=240,
        status="ok",
        plane=PLANE,
        inlier_fraction=0.8,
        objects=list(objects),
        hand=hand,
    )


def test_speed_and_vertical_velocity_from_known_motion():
    tracker = ActionTracker()
    first = tracker.features(frame(0, [0.0, 0.3, 1.0]), None)
    assert first is not None and first.shape == (EXTRA,) and first[0] == 0.0
    f = tracker.features(frame(1, [0.03, 0.26, 1.0]), None)  # 0.05 m in 0.1 s; 4 cm up
    assert f is not None
    assert abs(f[0] - 0.5) < 1e-9 and abs(f[1] - 0.4) < 1e-9
    assert abs(f[4] - 0.24) < 1e-9  # hand centroid 24 cm above the table


def test_state_resets_when_seq_goes_backwards_and_without_a_hand():
    tracker = ActionTracker()
    tracker.features(frame(5, [0.0, 0.3, 1.0]), None)
    f = tracker.features(frame(0, [0.3, 0.3, 1.0]), None)  # a new stream: no speed from the old one
    assert f is not None and f[0] == 0.0
    assert tracker.features(frame(1, None), None) is None
    f = tracker.features(frame(2, [0.5, 0.3, 1.0]), None)
    assert f is not None and f[0] == 0.0


def test_target_is_the_nearest_object_where_the_hand_is_heading():
    hand = hyp([100, 100, 20, 20], [0.0, 0.3, 1.0])
    left = hyp([0, 0, 10, 10], [-0.10, 0.3, 1.0])
    right = hyp([200, 200, 10, 10], [0.12, 0.3, 1.0])
    assert select_target(hand, [left, right]) == 0
    assert select_target(hand, [left, right], np.array([0.5, 0.0, 0.0])) == 1  # moving right
    assert select_target(hand, []) is None
    assert box_overlap([0, 0, 10, 10], [5, 5, 10, 10]) == 0.25


def test_velocity_is_over_the_window_before_the_frame():
    tracker = ActionTracker()
    assert tracker.velocity(frame(0, [0.0, 0.3, 1.0])) is None
    tracker.features(frame(0, [0.0, 0.3, 1.0]), None)
    tracker.features(frame(1, [0.01, 0.3, 1.0]), None)
    v = tracker.velocity(frame(2, [0.02, 0.3, 1.0]))
    assert v is not None and np.allclose(v, [0.1, 0.0, 0.0])


def test_a_held_object_stays_the_target_when_another_comes_nearer():
    tracker = ActionTracker()
    held = hyp([100, 100, 20, 20], [0.02, 0.3, 1.0])
    other = hyp([200, 100, 20, 20], [0.20, 0.3, 1.0])
    first = frame(0, [0.0, 0.3, 1.0], [held, other])
    assert tracker.choose_target(first) == 0
    tracker.features(first, 0)
    # the hand carries the held object 10 cm towards the other one, which is now nearest
    carried = hyp([110, 100, 20, 20], [0.12, 0.3, 1.0])
    second = frame(1, [0.10, 0.3, 1.0], [other, carried])
    assert select_target(second.hand, second.objects, tracker.velocity(second)) == 0  # by look-ahead alone
    assert tracker.choose_target(second) == 1
