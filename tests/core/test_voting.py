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
    """Contiguous frames from (label, count) runs; stamps are seq * 1 ms."""
    out: list[tuple[int, int, Label]] = []
    for label, n in runs:
        for _ in range(n):
            seq = start + len(out)
            out.append((seq, seq * 1_000_000, label))
    return out


def vote(stream: list[tuple[int, int, Label]], **params: int) -> list[Segment]:
    voter = ExecutionVoter(**params)
    out: list[Segment] = []
    for f in stream:
        out += voter.push(*f)
    return out + voter.flush()


def test_clean_runs_become_one_execution_each_with_exact_bounds() -> None:
    stream = frames((None, 5), (POT_GRASP, 10), (POT_MOVE, 12), (None, 6))
    got = vote(stream, window=5, min_frames=4)
    assert [s.label for s in got] == [POT_GRASP, POT_MOVE]
    grasp, move = got
    assert (grasp.first_seq, grasp.last_seq, grasp.frames, grasp.vote_share) == (5, 14, 10, 1.0)
    assert (move.first_seq, move.last_seq, move.frames) == (15, 26, 12)
    assert (move.first_stamp_ns, move.last_stamp_ns) == (15_000_000, 26_000_000)


def test_blips_shorter_than_the_minimum_are_absorbed() -> None:
    # a 3-frame wrong run survives a window of 1 but not min_frames 4: absorbed into the grasp
    stream = frames((POT_GRASP, 8), (BOTTLE_MOVE, 3), (POT_GRASP, 8), (None, 5))
    got = vote(stream, window=1, min_frames=4)
    assert [s.label for s in got] == [POT_GRASP]
    assert (got[0].first_seq, got[0].last_seq, got[0].frames) == (0, 18, 19)
    assert got[0].vote_share == pytest.approx(16 / 19)
    # with min_frames 3 the blip is an execution of its own, splitting the grasp
    assert [s.label for s in vote(stream, window=1, min_frames=3)] == [POT_GRASP, BOTTLE_MOVE, POT_GRASP]


def test_the_window_majority_removes_isolated_flips() -> None:
    stream = frames((POT_GRASP, 6), (CUP_TILT, 1), (POT_GRASP, 1), (BOTTLE_MOVE, 1), (POT_GRASP, 6))
    got = vote(stream, window=5, min_frames=2)
    assert [s.label for s in got] == [POT_GRASP]
    # without a window, min_frames 2 alone absorbs them too; with neither, every flip is an execution
    assert [s.label for s in vote(stream, window=1, min_frames=2)] == [POT_GRASP]
    assert [s.label for s in vote(stream, window=1, min_frames=1)] == [
        POT_GRASP,
        CUP_TILT,
        POT_GRASP,
        BOTTLE_MOVE,
        POT_GRASP,
    ]


def test_an_idle_stretch_ends_an_execution_and_short_idle_does_not() -> None:
    two = frames((POT_GRASP, 8), (None, 6), (POT_GRASP, 8))
    assert [s.label for s in vote(two, window=3, min_frames=4)] == [POT_GRASP, POT_GRASP]
    one = frames((POT_GRASP, 8), (None, 2), (POT_GRASP, 8))
    assert [(s.label, s.frames) for s in vote(one, window=1, min_frames=4)] == [(POT_GRASP, 18)]


def test_a_gap_in_seq_numbers_does_not_split_an_execution() -> None:
    stream = frames((POT_GRASP, 6)) + frames((POT_GRASP, 6), start=40) + frames((None, 6), start=46)
    got = vote(stream, window=5, min_frames=4)
    assert [(s.label, s.first_seq, s.last_seq, s.frames) for s in got] == [(POT_GRASP, 0, 45, 12)]


def test_executions_are_emitted_once_ended_and_flush_closes_the_open_one() -> None:
    voter = ExecutionVoter(window=3, min_frames=2)
    emitted: list[Segment] = []
    for f in frames((POT_GRASP, 5), (POT_MOVE, 5)):
        emitted += voter.push(*f)
    assert [s.label for s in emitted] == [POT_GRASP]  # the move has not ended yet
    assert [s.label for s in voter.flush()] == [POT_MOVE]
    assert voter.flush() == []
    # after a flush the next stream starts afresh: nothing carries over
    assert [s.label for s in vote(frames((POT_TILT, 1)), window=3, min_frames=2)] == []


def test_a_short_run_at_the_end_of_a_stream_is_noise() -> None:
    got = vote(frames((POT_GRASP, 6), (POT_MOVE, 2)), window=1, min_frames=3)
    assert [(s.label, s.frames) for s in got] == [(POT_GRASP, 8)]


def test_invalid_parameters_raise() -> None:
    with pytest.raises(ValueError):
        ExecutionVoter(window=0)
    with pytest.raises(ValueError):
        ExecutionVoter(min_frames=0)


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
    # around the flips the 3-frame windows hold three different labels: no evidence of any change
    stream = frames((POT_GRASP, 6), (CUP_TILT, 1), (BOTTLE_MOVE, 1), (POT_MOVE, 6))
    got = vote(stream, window=3, min_frames=1)
    assert [(s.label, s.first_seq, s.last_seq) for s in got] == [(POT_GRASP, 0, 7), (POT_MOVE, 8, 13)]
