import dataclasses

import numpy as np

from procmem.core.actions import (
    EXTRA,
    LONG_S,
    LOST_S,
    RAW,
    ActionTracker,
    box_overlap,
    metric_size,
    select_target,
)
from procmem.core.hypotheses import Hypotheses, Hypothesis

PATCH = np.zeros((32, 32), np.uint8)
FPS = 10  # the frames below are 0.1 s apart unless a test says otherwise
LOST_FRAMES = round(LOST_S * FPS)
PLANE = [0.0, -1.0, 0.0, 0.5]  # table 0.5 m below the camera; "up" is -y


def hyp(box, centroid, height=0.05, angle=0.0):
    return Hypothesis(
        box=box, area=box[2] * box[3], centroid=centroid, height=height, angle=angle, patch=PATCH
    )


def frame(seq, hand_centroid, objects=(), stamp_ns=None):
    hand = hyp([100, 100, 20, 20], list(hand_centroid)) if hand_centroid is not None else None
    return Hypotheses(
        seq=seq,
        stamp_ns=seq * 100_000_000 if stamp_ns is None else stamp_ns,
        frame_id="cam",
        width=320,
        plane=PLANE,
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


def test_long_window_keeps_a_lift_after_the_hand_comes_to_rest():
    tracker = ActionTracker()
    ups = [0.30, 0.30, 0.27, 0.24, 0.21, 0.21, 0.21, 0.21]  # camera y: the hand rises 9 cm, then rests
    feats = [tracker.features(frame(i, [0.0, y, 1.0]), None) for i, y in enumerate(ups)]
    last = feats[-1]
    assert last is not None and last.shape == (EXTRA,) and last[0] == 0.0  # still now
    long = last[RAW:]
    assert abs(long[0] - 0.09) < 1e-9 and abs(long[1] - 0.09) < 1e-9 and long[2] == 0.0  # risen 9 cm
    assert abs(long[3] - 0.3) < 1e-9 and long[5] == 0.0  # peak 3 cm per 0.1 s; still over the last 3
    assert abs(long[-1] - len(ups) / (LONG_S * FPS)) < 1e-9  # the share of the second covered


def test_a_held_object_stays_the_target_when_another_comes_nearer():
    tracker = ActionTracker()
    held = hyp([100, 100, 20, 20], [0.02, 0.3, 1.0])
    other = hyp([200, 100, 20, 20], [0.20, 0.3, 1.0])
    first = frame(0, [0.0, 0.3, 1.0], [held, other])
    assert tracker.choose_target(first) == 0
    tracker.features(first, 0)
    # the hand carries the held object 10 cm towards the other one, which now lies on its line of
    # motion (the carried one 4 cm beside it): by aim alone the hand heads for the other one
    carried = hyp([110, 100, 20, 20], [0.12, 0.34, 1.0])
    held_beside = dataclasses.replace(
        first, objects=[dataclasses.replace(held, centroid=[0.02, 0.34, 1.0]), other]
    )
    tracker = ActionTracker()
    assert tracker.choose_target(held_beside) == 0
    tracker.features(held_beside, 0)
    second = frame(1, [0.10, 0.3, 1.0], [other, carried])
    assert select_target(second.hand, second.objects, tracker.velocity(second)) == 0
    assert tracker.choose_target(second) == 1  # but it moved with the hand: still the target


def test_a_big_object_counts_as_held_and_keeps_its_label_while_it_merges():
    tracker = ActionTracker()
    pot = Hypothesis(
        box=[100, 100, 60, 60], area=3600, centroid=[0.12, 0.3, 1.0], height=0.15, angle=0.0, patch=PATCH
    )
    assert metric_size(pot, 320) > 0.2  # 60 px at 1 m: 21 cm, so held 12 cm from its centroid
    other = hyp([250, 100, 20, 20], [0.40, 0.3, 1.0])
    pot_score, toaster_score = np.array([2.0, -1.0]), np.array([-1.0, 1.0])
    for seq in range(3):  # the hand holds the pot still: the pot is recognised
        f = frame(seq, [0.0, 0.3, 1.0], [pot, other])
        assert tracker.choose_target(f) == 0
        assert tracker.target_label(pot_score) == 0
        tracker.features(f, 0)
    # the pot merges with what it is tilted over: a blob 10 cm away, classified as the other class
    merged = hyp([100, 100, 90, 60], [0.22, 0.3, 1.0])
    f = frame(3, [0.0, 0.3, 1.0], [merged, other])
    assert tracker.choose_target(f) == 0
    assert tracker.target_label(toaster_score) == 0  # 3 frames of pot outvote one of toaster
    tracker.features(f, 0)
    # released: the hand leaves fast for the other object, whose label starts afresh
    f = frame(4, [0.30, 0.3, 1.0], [merged, other])
    assert tracker.choose_target(f) == 1
    assert tracker.target_label(toaster_score) == 1


def test_a_carried_object_stays_held_as_it_swings_away_but_a_touched_one_does_not():
    def run(carry: bool) -> tuple[int | None, int]:
        tracker = ActionTracker()
        scores = np.array([2.0, -1.0])
        lift = 0.03 if carry else 0.0  # the hand lifts the object 3 cm, or stays put
        for seq, y in enumerate([0.3, 0.3 - lift]):  # 8 cm from the hand: held (hold 11.8 cm)
            f = frame(seq, [0.0, y, 1.0], [hyp([130, 100, 20, 20], [0.08, y, 1.0])])
            assert tracker.choose_target(f) == 0
            tracker.target_label(scores)
            tracker.features(f, 0)
        # tilted: its centroid swings to 16 cm from the still hand
        y = 0.3 - lift
        swung = hyp([150, 90, 20, 20], [0.16, y, 1.0])
        f = frame(2, [0.0, y, 1.0], [swung, hyp([250, 90, 20, 20], [0.40, y, 1.0])])
        assert tracker.choose_target(f) == 0
        tracker.target_label(-0.5 * scores)
        tracker.features(f, 0)
        # another object is now nearer to the hand than the swung one
        f = frame(3, [0.0, y, 1.0], [hyp([60, 90, 20, 20], [-0.10, y, 1.0]), swung])
        return tracker.choose_target(f), tracker.target_label(-0.5 * scores)

    assert run(carry=True) == (1, 0)  # still held: the swung object, with the class of the carry
    assert run(carry=False) == (0, 1)  # never carried: released, the nearer object, its own class


def _carry(tracker: ActionTracker, scores: np.ndarray) -> float:
    """Frames 0-2: the hand lifts an object 8 cm from it by 3 cm a frame (carried); the y it ends at."""
    for seq in range(3):
        y = 0.3 - 0.03 * seq
        f = frame(seq, [0.0, y, 1.0], [hyp([130, 100, 20, 20], [0.08, y, 1.0])])
        assert tracker.choose_target(f) == 0
        assert tracker.target_label(scores) == 0
        tracker.features(f, 0)
    return 0.3 - 0.06


def test_a_lost_carried_object_keeps_its_class_until_it_reappears():
    tracker = ActionTracker()
    bottle, cup = np.array([2.0, -1.0]), np.array([-1.0, 1.0])
    y = _carry(tracker, bottle)
    # the carried object vanishes (joins the arm's region): only a cup 40 cm away is left; it
    # stands in under the carried object's class, and its own scores do not enter that class
    far = hyp([250, 100, 20, 20], [0.40, 0.3, 1.0])
    for seq in range(3, 8):
        f = frame(seq, [0.0, y, 1.0], [far])
        assert tracker.choose_target(f) == 0
        assert tracker.target_label(3 * cup) == 0
        tracker.features(f, 0)
    # it reappears next to the hand, looking like the other class: its track resumes (6 of
    # bottle against 1 of cup) and it counts as carried again
    back = hyp([110, 100, 20, 20], [0.10, y, 1.0])
    f = frame(8, [0.0, y, 1.0], [far, back])
    assert tracker.choose_target(f) == 1
    assert tracker.target_label(cup) == 0
    tracker.features(f, 1)
    assert tracker._past[-1].carried


def test_a_lost_carried_object_is_forgotten_after_lost_frames():
    tracker = ActionTracker()
    bottle, cup = np.array([2.0, -1.0]), np.array([-1.0, 1.0])
    y = _carry(tracker, bottle)
    far = hyp([250, 100, 20, 20], [0.40, 0.3, 1.0])
    for seq in range(3, 4 + LOST_FRAMES):
        f = frame(seq, [0.0, y, 1.0], [far])
        tracker.choose_target(f)
        tracker.target_label(cup)
        tracker.features(f, 0)
    f = frame(4 + LOST_FRAMES, [0.0, y, 1.0], [far, hyp([110, 100, 20, 20], [0.10, y, 1.0])])
    assert tracker.choose_target(f) == 1
    assert tracker.target_label(cup) == 1  # a new object, nothing carried over


def test_the_carried_path_grows_while_carrying_and_restarts_with_a_new_object():
    tracker = ActionTracker()
    scores = np.array([2.0, -1.0])
    paths = []
    for seq in range(4):  # the hand lifts an object 8 cm from it by 3 cm a frame
        y = 0.3 - 0.03 * seq
        f = frame(seq, [0.0, y, 1.0], [hyp([100, 100, 20, 20], [0.08, y, 1.0])])
        tracker.choose_target(f)
        tracker.target_label(scores)
        feats = tracker.features(f, 0)
        assert feats is not None
        paths.append(feats[RAW - 1])
    assert paths[0] == 0.0 and np.allclose(np.diff(paths), 0.03)  # carried from the 2nd frame
    # the hand leaves the view, then reaches for another object: a new track, nothing carried
    gone = frame(4, None, [hyp([250, 100, 20, 20], [0.42, 0.3, 1.0])])
    assert tracker.choose_target(gone) is None and tracker.features(gone, None) is None
    f = frame(5, [0.40, 0.3, 1.0], [hyp([250, 100, 20, 20], [0.42, 0.3, 1.0])])
    assert tracker.choose_target(f) == 0
    tracker.target_label(scores)
    feats = tracker.features(f, 0)
    assert feats is not None and feats[RAW - 1] == 0.0


def test_a_carried_object_left_where_it_was_is_released_not_lost():
    tracker = ActionTracker()
    bottle, cup = np.array([2.0, -1.0]), np.array([-1.0, 1.0])
    y = _carry(tracker, bottle)
    put = hyp([130, 100, 20, 20], [0.08, y, 1.0])
    # the hand leaves fast (10 cm a frame) towards a cup: the object stays where it was put
    other = hyp([250, 100, 20, 20], [0.40, y, 1.0])
    for seq, x in enumerate([0.10, 0.20, 0.30], start=3):
        f = frame(seq, [x, y, 1.0], [put, other])
        k = tracker.choose_target(f)
        tracker.target_label(cup if k == 1 else bottle)
        tracker.features(f, k)
    f = frame(6, [0.38, y, 1.0], [put, other])
    assert tracker.choose_target(f) == 1
    assert tracker.target_label(cup) == 1  # not a stand-in for the bottle


def motion(fps: float, keep: float = 1.0) -> list[Hypotheses]:
    """2 s of a hand reaching 20 cm right with minimum-jerk timing, lifting an object for the
    second half, seen at ``fps`` with a seeded share ``1 - keep`` of the frames dropped."""
    rng = np.random.default_rng(3)
    out = []
    for seq in range(int(2 * fps) + 1):
        t = seq / fps
        s = min(t / 2, 1.0)
        x = 0.2 * s**3 * (10 - 15 * s + 6 * s * s)
        y = 0.3 - 0.06 * max(0.0, t - 1.0)
        if rng.random() < keep or seq == int(2 * fps):
            obj = hyp([100, 100, 20, 20], [x + 0.06, y, 1.0])
            out.append(frame(seq, [x, y, 1.0], [obj], stamp_ns=round(t * 1e9)))
    return out


def last_features(frames: list[Hypotheses]) -> np.ndarray:
    tracker = ActionTracker()
    feats = None
    for f in frames:
        k = tracker.choose_target(f)
        tracker.target_label(np.array([1.0, 0.0]))
        feats = tracker.features(f, k)
    assert feats is not None
    return feats


def test_the_features_measure_seconds_so_frame_rate_and_drops_leave_them_alone():
    at10 = last_features(motion(10))
    for fps, keep in ((30, 1.0), (60, 1.0), (30, 0.7), (15, 0.8)):
        got = last_features(motion(fps, keep))
        # speeds, windowed changes, heights, the long window: the same motion gives the same values
        assert np.allclose(got, at10, atol=0.03), (fps, keep, np.round(got - at10, 3))


def test_a_distractor_the_hand_passes_is_never_carried_and_the_target_is_on_its_path():
    tracker = ActionTracker()
    scores = np.array([2.0, -1.0])
    distractor = hyp([200, 120, 20, 20], [0.06, 0.34, 1.0])  # 4 cm beside the hand's path
    goal = hyp([60, 100, 20, 20], [-0.20, 0.3, 1.0])  # where the hand is heading
    for seq in range(6):  # the hand sweeps left at 0.5 m/s, past the distractor
        x = 0.15 - 0.05 * seq
        f = frame(seq, [x, 0.3, 1.0], [distractor, goal])
        k = tracker.choose_target(f)
        tracker.target_label(scores)
        tracker.features(f, k)
        assert not tracker._past[-1].carried  # touched on the way, never moving with the hand
        if seq >= 3:  # once the distractor is behind (hysteresis of 2 cm before)
            assert k == 1, seq  # the object on its line of motion, not the nearest


def test_the_hand_reaching_over_a_laden_plate_reaches_for_what_is_on_it():
    hand = hyp([100, 100, 20, 20], [0.0, 0.25, 1.0])
    dish = Hypothesis(
        box=[80, 90, 60, 40], area=2000, centroid=[0.0, 0.29, 1.0], height=0.018, angle=0.0, patch=PATCH
    )
    bread = Hypothesis(
        box=[95, 95, 30, 25], area=600, centroid=[0.005, 0.28, 1.0], height=0.04, angle=0.0, patch=PATCH
    )
    assert select_target(hand, [dish, bread]) == 1
    assert select_target(hand, [dish]) == 0


def test_after_a_put_down_the_hold_ends_so_the_next_action_starts_afresh():
    tracker = ActionTracker()
    bread, toaster = np.array([2.0, -1.0]), np.array([-1.0, 1.0])
    y = _carry(tracker, bread)
    # the bread sits in the toaster, one region with it, beside the still hand: still the bread
    merged = hyp([130, 100, 40, 30], [0.10, y, 1.0])
    for seq in range(3, 6):
        f = frame(seq, [0.0, y, 1.0], [merged])
        assert tracker.choose_target(f) == 0
        assert tracker.target_label(toaster) == 0
        tracker.features(f, 0)
        tracker.note_action("put_down", f.stamp_ns)
    # recognition has said idle for 0.3 s: let go; the push-down that follows is the toaster's
    for seq in range(6, 10):
        f = frame(seq, [0.0, y, 1.0], [merged])
        k = tracker.choose_target(f)
        label = tracker.target_label(toaster)
        tracker.features(f, k)
        tracker.note_action("idle", f.stamp_ns)
    assert label == 1
