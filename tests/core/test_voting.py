"""Voting core: sequence-level voting (spec 3.6) and the streaming frame-level voter."""

from __future__ import annotations

import pytest

from procmem.core.voting import vote_sequences
from procmem.tasks import TASKS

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
