"""Voting core: sequence-level voting (docs/memory.md, Voting) and the streaming frame-level voter."""

from __future__ import annotations

import pytest

from procmem.core.tasks import TASKS
from procmem.core.voting import (
    ExecutionVoter,
    Label,
    Segment,
    edit_score,
    f1_counts,
    f1_score,
    vote_sequences,
)

WATER = list(TASKS["water-flower"])
POT_GRASP, POT_MOVE, POT_TILT, POT_PUT = WATER
BOTTLE_MOVE = ("bottle", "move")
CUP_TILT = ("cup", "tilt")


def test_identical_sequences_vote_to_themselves() -> None:
    assert vote_sequences([WATER, WATER, WATER]) == WATER


def test_a_wrong_step_is_outvoted_position_by_position() -> None:
    noisy = [POT_GRASP, BOTTLE_MOVE, POT_TILT, POT_PUT]
    other = [POT_GRASP, POT_MOVE, CUP_TILT, POT_PUT]
    assert vote_sequences([noisy, WATER, other]) == WATER


def test_the_whole_pair_is_voted_not_each_channel() -> None:
    # per channel, "watering_pot" and "move" would each win 2:1, giving a pair nobody saw
    seqs = [[("watering_pot", "tilt")], [("bottle", "move")], [("watering_pot", "move")]]
    assert vote_sequences(seqs) == [("watering_pot", "tilt")]


def test_ties_go_to_the_earliest_sequence() -> None:
    assert vote_sequences([[BOTTLE_MOVE], [POT_MOVE]]) == [BOTTLE_MOVE]
    assert vote_sequences([[POT_MOVE], [BOTTLE_MOVE]]) == [POT_MOVE]
    assert vote_sequences([[CUP_TILT], [POT_MOVE], [BOTTLE_MOVE]]) == [CUP_TILT]
    # a tie among the sequences that reach a position, the earliest of those wins
    assert vote_sequences([[POT_GRASP], [POT_GRASP, CUP_TILT], [POT_GRASP, POT_TILT]]) == [
        POT_GRASP,
        CUP_TILT,
    ]


def test_length_is_the_most_common_one() -> None:
    short = WATER[:3]
    assert vote_sequences([WATER, short, WATER]) == WATER
    assert vote_sequences([short, WATER, short]) == short
    longer = [*WATER, CUP_TILT]
    assert vote_sequences([WATER, longer, WATER, short]) == WATER


def test_length_ties_go_to_the_longer_and_its_tail_comes_from_who_has_it() -> None:
    short = [POT_GRASP, POT_MOVE]
    assert vote_sequences([short, WATER]) == WATER
    assert vote_sequences([WATER, short]) == WATER
    # positions past the short sequences are voted among the long ones only
    long_a = [POT_GRASP, POT_MOVE, CUP_TILT]
    long_b = [POT_GRASP, POT_MOVE, POT_TILT]
    assert vote_sequences([short, long_a]) == long_a
    assert vote_sequences([short, long_a, short, long_b, long_b]) == long_b


def test_lists_as_pairs_are_accepted_and_tuples_returned() -> None:
    as_lists = [[list(p) for p in WATER], [list(p) for p in WATER]]
    assert vote_sequences(as_lists) == WATER


def test_bad_input_raises() -> None:
    with pytest.raises(ValueError):
        vote_sequences([])
    with pytest.raises(ValueError):
        vote_sequences([[("watering_pot",)]])


def frames(*runs: tuple[Label, int], start: int = 0) -> list[tuple[int, int, Label]]:
    """Contiguous frames from (label, count) runs, at 10 frames/s (stamps seq * 100 ms)."""
    out: list[tuple[int, int, Label]] = []
    for label, n in runs:
        for _ in range(n):
            seq = start + len(out)
            out.append((seq, seq * 100_000_000, label))
    return out


def vote(stream: list[tuple[int, int, Label]], **params: float) -> list[Segment]:
    voter = ExecutionVoter(**params)
    out: list[Segment] = []
    for f in stream:
        out += voter.push(*f)
    return out + voter.flush()


def test_clean_runs_become_one_execution_each_with_exact_bounds() -> None:
    stream = frames((None, 5), (POT_GRASP, 10), (POT_MOVE, 12), (None, 6))
    got = vote(stream, window_s=0.4, min_duration_s=0.3)
    assert [s.label for s in got] == [POT_GRASP, POT_MOVE]
    grasp, move = got
    assert (grasp.first_seq, grasp.last_seq, grasp.frames, grasp.vote_share) == (5, 14, 10, 1.0)
    assert (move.first_seq, move.last_seq, move.frames) == (15, 26, 12)
    assert (move.first_stamp_ns, move.last_stamp_ns) == (1_500_000_000, 2_600_000_000)


def test_blips_shorter_than_the_minimum_are_absorbed() -> None:
    # a 3-frame wrong run survives a window of 1 but not min_frames 4: absorbed into the grasp
    stream = frames((POT_GRASP, 8), (BOTTLE_MOVE, 3), (POT_GRASP, 8), (None, 5))
    got = vote(stream, window_s=0, min_duration_s=0.3)
    assert [s.label for s in got] == [POT_GRASP]
    assert (got[0].first_seq, got[0].last_seq, got[0].frames) == (0, 18, 19)
    assert got[0].vote_share == pytest.approx(16 / 19)
    # with min_frames 3 the blip is an execution of its own, splitting the grasp (a move of the
    # pot in hand, whatever its frames name)
    assert [s.label for s in vote(stream, window_s=0, min_duration_s=0.2)] == [
        POT_GRASP,
        POT_MOVE,
        POT_GRASP,
    ]


def test_the_window_majority_removes_isolated_flips() -> None:
    stream = frames((POT_GRASP, 6), (CUP_TILT, 1), (POT_GRASP, 1), (BOTTLE_MOVE, 1), (POT_GRASP, 6))
    got = vote(stream, window_s=0.4, min_duration_s=0.1)
    assert [s.label for s in got] == [POT_GRASP]
    # without a window, min_frames 2 alone absorbs them too; with neither, every flip is an
    # execution (of the pot in hand)
    assert [s.label for s in vote(stream, window_s=0, min_duration_s=0.1)] == [POT_GRASP]
    assert [s.label for s in vote(stream, window_s=0, min_duration_s=0)] == [
        POT_GRASP,
        POT_TILT,
        POT_GRASP,
        POT_MOVE,
        POT_GRASP,
    ]


def test_an_idle_stretch_ends_an_execution_and_short_idle_does_not() -> None:
    two = frames((POT_GRASP, 8), (None, 6), (POT_GRASP, 8))
    assert [s.label for s in vote(two, window_s=0.2, min_duration_s=0.3)] == [POT_GRASP, POT_GRASP]
    one = frames((POT_GRASP, 8), (None, 2), (POT_GRASP, 8))
    assert [(s.label, s.frames) for s in vote(one, window_s=0, min_duration_s=0.3)] == [(POT_GRASP, 18)]


def test_a_gap_in_seq_numbers_does_not_split_an_execution() -> None:
    stream = frames((POT_GRASP, 6)) + frames((POT_GRASP, 6), start=40) + frames((None, 6), start=46)
    got = vote(stream, window_s=0.4, min_duration_s=0.3)
    assert [(s.label, s.first_seq, s.last_seq, s.frames) for s in got] == [(POT_GRASP, 0, 45, 12)]


def test_executions_are_emitted_once_ended_and_flush_closes_the_open_one() -> None:
    voter = ExecutionVoter(window_s=0.2, min_duration_s=0.1)
    emitted: list[Segment] = []
    for f in frames((POT_GRASP, 5), (POT_MOVE, 5)):
        emitted += voter.push(*f)
    assert [s.label for s in emitted] == [POT_GRASP]  # the move has not ended yet
    assert [s.label for s in voter.flush()] == [POT_MOVE]
    assert voter.flush() == []
    # after a flush the next stream starts afresh: nothing carries over
    assert [s.label for s in vote(frames((POT_TILT, 1)), window_s=0.2, min_duration_s=0.1)] == []


def test_a_short_run_at_the_end_of_a_stream_is_noise() -> None:
    got = vote(frames((POT_GRASP, 6), (POT_MOVE, 2)), window_s=0, min_duration_s=0.2)
    assert [(s.label, s.frames) for s in got] == [(POT_GRASP, 8)]


def test_invalid_parameters_raise() -> None:
    with pytest.raises(ValueError):
        ExecutionVoter(window_s=-0.1)
    with pytest.raises(ValueError):
        ExecutionVoter(min_duration_s=-0.1)


def test_edit_score_is_one_minus_normalised_levenshtein() -> None:
    assert edit_score(WATER, WATER) == 1.0
    assert edit_score([], []) == 1.0
    assert edit_score(WATER[:3], WATER) == pytest.approx(0.75)  # one deletion
    assert edit_score([POT_GRASP, CUP_TILT, POT_TILT, POT_PUT], WATER) == pytest.approx(0.75)  # substitution
    assert edit_score([*WATER, CUP_TILT, CUP_TILT], WATER) == pytest.approx(1 - 2 / 6)
    assert edit_score([], WATER) == 0.0


def test_f1_counts_match_segments_by_iou_and_label_once() -> None:
    truth = [(POT_GRASP, 0, 9), (POT_MOVE, 10, 19)]
    assert f1_counts(truth, truth, 0.5) == (2, 0, 0)
    shifted = [(POT_GRASP, 0, 5), (POT_MOVE, 6, 19)]  # IoU 0.6 and 0.714
    assert f1_counts(shifted, truth, 0.5) == (2, 0, 0)
    assert f1_counts(shifted, truth, 0.65) == (1, 1, 1)
    wrong = [(POT_GRASP, 0, 9), (CUP_TILT, 10, 19)]
    assert f1_counts(wrong, truth, 0.1) == (1, 1, 1)
    split = [(POT_GRASP, 0, 4), (POT_GRASP, 5, 9), (POT_MOVE, 10, 19)]  # the second half is a duplicate
    assert f1_counts(split, truth, 0.25) == (2, 1, 0)
    assert f1_score(2, 1, 0) == pytest.approx(0.8)
    assert f1_score(0, 0, 0) == 1.0
    assert f1_counts([], truth, 0.1) == (0, 0, 2)


def test_a_window_without_a_majority_keeps_the_previous_label() -> None:
    # around the flips the 3-frame windows hold three different actions: no evidence of any change
    stream = frames((POT_GRASP, 6), (CUP_TILT, 1), (("bottle", "put_down"), 1), (POT_MOVE, 6))
    got = vote(stream, window_s=0.2, min_duration_s=0)
    assert [(s.label, s.first_seq, s.last_seq) for s in got] == [(POT_GRASP, 0, 7), (POT_MOVE, 8, 13)]


def timed(
    runs: list[tuple[Label, float]], fps: float, keep: float = 1.0, jitter: float = 0.0, flip: int = 7
) -> list:
    """Frames of (label, seconds) runs at ``fps``; a seeded share ``1 - keep`` dropped; stamps
    jittered by up to ``jitter`` of a frame period; every ``flip``-th frame of an execution
    mislabelled (0: none)."""
    import numpy as np

    rng = np.random.default_rng(5)
    out, t, seq = [], 0.0, 0
    for label, seconds in runs:
        end = t + seconds
        while t < end - 1e-9:
            stamp = round((t + rng.uniform(-jitter, jitter) / fps) * 1e9)
            flipped = CUP_TILT if label is not None and flip and seq % flip == 3 else label
            if rng.random() < keep:
                out.append((seq, stamp, flipped))
            seq, t = seq + 1, t + 1 / fps
    return out


RUNS: list[tuple[Label, float]] = [(None, 0.6), (POT_GRASP, 1.1), (None, 0.3), (POT_MOVE, 0.9), (None, 0.6)]


@pytest.mark.parametrize("fps", [5, 10, 15, 30, 60])
def test_the_voter_counts_seconds_so_every_frame_rate_gives_the_same_executions(fps: float) -> None:
    at10 = vote(timed(RUNS, 10))
    got = vote(timed(RUNS, fps))
    assert [s.label for s in got] == [s.label for s in at10] == [POT_GRASP, POT_MOVE]
    for a, b in zip(got, at10, strict=True):  # the same bounds, to within a flip and a frame
        assert abs(a.first_stamp_ns - b.first_stamp_ns) <= 0.15e9 + 1e9 / fps
        assert abs(a.last_stamp_ns - b.last_stamp_ns) <= 0.15e9 + 1e9 / fps


@pytest.mark.parametrize(("fps", "keep"), [(30, 0.8), (30, 0.5), (15, 0.8)])
def test_dropped_frames_and_jittered_stamps_change_nothing(fps: float, keep: float) -> None:
    got = vote(timed(RUNS, fps, keep=keep, jitter=0.3))
    assert [s.label for s in got] == [POT_GRASP, POT_MOVE]


def test_a_blip_is_judged_by_its_duration_not_its_frame_count() -> None:
    # 0.1 s of another label is noise at any rate: 1 frame at 10 fps, 6 at 60 fps
    runs: list[tuple[Label, float]] = [(POT_GRASP, 1.0), (BOTTLE_MOVE, 0.1), (POT_GRASP, 1.0), (None, 1.0)]
    for fps in (10, 60):
        assert [s.label for s in vote(timed(runs, fps, flip=0), window_s=0, min_duration_s=0.2)] == [
            POT_GRASP
        ]
    # 0.4 s is an execution of its own, at any rate
    runs[1] = (BOTTLE_MOVE, 0.4)
    for fps in (10, 60):
        assert [s.label for s in vote(timed(runs, fps, flip=0), window_s=0, min_duration_s=0.2)] == [
            POT_GRASP,
            POT_MOVE,
            POT_GRASP,
        ]


def test_an_execution_is_emitted_once_the_delay_in_seconds_has_passed() -> None:
    voter = ExecutionVoter(window_s=0.5, min_duration_s=0.2)
    assert voter.delay_s == pytest.approx(0.45)
    for fps in (10, 30):
        voter = ExecutionVoter(window_s=0.5, min_duration_s=0.2)
        stream = timed([(POT_GRASP, 1.0), (None, 2.0)], fps, flip=0)
        emitted_at = next(t for s, t, lab in stream if voter.push(s, t, lab))
        last = max(t for s, t, lab in stream if lab is not None)
        assert 0.45 <= (emitted_at - last) / 1e9 <= 0.45 + 1.5 / fps


def test_the_object_is_voted_inside_the_actions_run() -> None:
    # a pot misclassified as a bottle for 0.3 s of its grasp is one grasp of the pot, not three
    bottle_grasp = ("bottle", "grasp")
    stream = frames((None, 4), (POT_GRASP, 10), (bottle_grasp, 3), (POT_GRASP, 5), (None, 6))
    got = vote(stream, window_s=0.4, min_duration_s=0.2)
    assert [(s.label, s.first_seq, s.last_seq, s.votes) for s in got] == [(POT_GRASP, 4, 21, 15)]
    # a grasp's object is what most of its second half names: the hand passed a cup first
    cup_grasp, pot_grasp = ("cup", "grasp"), POT_GRASP
    stream = frames((None, 4), (cup_grasp, 5), (pot_grasp, 7), (None, 6))
    assert [s.label for s in vote(stream, window_s=0.4, min_duration_s=0.2)] == [pot_grasp]


HELD_RUNS: list[tuple[Label, float]] = [
    (None, 0.6),
    (POT_PUT, 0.5),  # the hand coming down on the pot to grasp it, taken for a put-down
    (None, 0.4),
    (POT_GRASP, 1.0),
    (POT_MOVE, 1.0),
    (POT_PUT, 0.8),
    (None, 0.5),
    (POT_PUT, 0.5),  # put down already: nothing in the hand to put down
    (None, 0.6),
]


@pytest.mark.parametrize(("fps", "keep"), [(10, 1.0), (30, 1.0), (30, 0.7), (60, 0.8)])
def test_a_put_down_with_nothing_held_is_noise(fps: float, keep: float) -> None:
    got = vote(timed(HELD_RUNS, fps, keep=keep, jitter=0.3, flip=0))
    assert [s.label for s in got] == [POT_GRASP, POT_MOVE, POT_PUT]
    grasp, put = got[0], got[-1]
    assert abs(grasp.first_stamp_ns - 1.5e9) <= 2e9 / fps  # it starts with the grasp, not before
    assert abs(put.last_stamp_ns - 4.3e9) <= 0.15e9 + 2e9 / fps  # the second put-down is not in it


def test_a_stream_may_begin_with_the_object_in_hand() -> None:
    # a move is evidence of a hold (the object travels with the hand): what follows acts on it
    runs: list[tuple[Label, float]] = [(POT_MOVE, 1.0), (CUP_TILT, 1.0), (POT_PUT, 0.8), (None, 0.6)]
    for fps in (10, 30):
        assert [s.label for s in vote(timed(runs, fps, flip=0))] == [POT_MOVE, POT_TILT, POT_PUT]


def test_what_the_hand_holds_is_what_it_moves_tilts_and_puts_down() -> None:
    # the carried pot named bottle (merged with the arm) and cup (tilted over it): still the pot
    runs: list[tuple[Label, float]] = [
        (None, 0.5),
        (POT_GRASP, 1.0),
        (BOTTLE_MOVE, 1.0),
        (CUP_TILT, 1.0),
        (("bottle", "put_down"), 0.8),
        (None, 0.5),
        (("bottle", "grasp"), 1.0),  # a new grasp: now the bottle is held
        (("cup", "move"), 1.0),
        (None, 0.6),
    ]
    for fps in (10, 30):
        got = vote(timed(runs, fps, flip=0))
        assert [s.label for s in got] == [
            POT_GRASP,
            POT_MOVE,
            POT_TILT,
            POT_PUT,
            ("bottle", "grasp"),
            BOTTLE_MOVE,
        ]
        assert got[1].votes == 0  # none of its frames named the pot


def test_the_hold_lasts_through_a_gap_and_ends_at_a_mark() -> None:
    grasp = timed([(None, 0.5), (POT_GRASP, 1.0)], 30, flip=0)
    put = [
        (s + 200, t + 3_000_000_000, lab) for s, t, lab in timed([(POT_PUT, 0.8), (None, 0.6)], 30, flip=0)
    ]
    # 1.5 s without frames (a camera stalled mid-carry) keep the pot in the hand
    assert [s.label for s in vote(grasp + put)] == [POT_GRASP, POT_PUT]
    voter = ExecutionVoter()
    for f in grasp:
        voter.push(*f)
    assert [s.label for s in voter.flush()] == [POT_GRASP]
    # after a mark (a new demonstration) nothing is held: the put-down is noise
    assert [s for f in put for s in voter.push(*f)] + voter.flush() == []
