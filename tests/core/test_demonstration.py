"""The demonstrator's session, on its own: what is learned, what is a cue, what is ignored."""

from __future__ import annotations

from procmem.core.demonstration import DemonstrationSession, Learn, Note, Recognize

GRASP, MOVE, TILT = ("pot", "grasp"), ("pot", "move"), ("pot", "tilt")


def test_executions_between_start_and_end_are_learned_and_others_extend_the_cue() -> None:
    s = DemonstrationSession()
    assert s.mark("start", "water", 10) == []
    assert s.execution(GRASP, 11) == [] and s.execution(MOVE, 12) == []
    assert s.mark("end", "water", 13) == [Learn("water", [GRASP, MOVE], 13)]
    assert s.execution(GRASP, 14) == [Recognize([GRASP], 14)]
    assert s.execution(MOVE, 15) == [Recognize([GRASP, MOVE], 15)]
    assert s.mark("reset", "water", 16) == []
    assert s.execution(TILT, 17) == [Recognize([TILT], 17)]


def test_a_demonstration_that_never_ends_is_cut_at_the_limit_and_its_rest_ignored() -> None:
    s = DemonstrationSession(demo_limit=2)
    s.mark("start", "long", 0)
    assert s.execution(GRASP, 1) == []
    note, learn = s.execution(MOVE, 2)
    assert isinstance(note, Note) and "reached 2 executions" in note.text
    assert learn == Learn("long", [GRASP, MOVE], 2)
    assert s.execution(TILT, 3) == []  # the rest of the cut demonstration
    assert s.mark("end", "long", 4) == []  # its end closes it quietly
    assert s.execution(TILT, 5) == [Recognize([TILT], 5)]


def test_ignored_marks_are_said_in_words_and_learn_nothing() -> None:
    s = DemonstrationSession(cue_limit=1)
    (note,) = s.mark("end", "water", 0)
    assert isinstance(note, Note) and "without a start" in note.text
    s.mark("start", "empty", 1)
    (note,) = s.mark("end", "empty", 2)
    assert isinstance(note, Note) and "empty demonstration" in note.text
    s.mark("start", "abandoned", 3)
    s.execution(GRASP, 4)
    (note,) = s.mark("reset", "next", 5)
    assert isinstance(note, Note) and "never ended" in note.text
    s.execution(GRASP, 6)
    assert s.execution(MOVE, 7) == [Recognize([MOVE], 7)]  # the cue keeps its newest cue_limit
