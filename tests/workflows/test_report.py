from __future__ import annotations

from procmem.workflows.report import activation_chart, activation_table

PROCS = ["a-task", "b-task"]
ACTS = {"a-task": {1: {"a-task": 0.2, "b-task": 0.0}, 2: {"a-task": 0.43, "b-task": 0.1}}}


def test_table_lists_every_cue_length_and_winner() -> None:
    text = activation_table(ACTS, PROCS, {("a-task", 1): "a-task", ("a-task", 2): "a-task"})
    rows = text.splitlines()[2:]
    assert len(rows) == 2
    assert "0.4300" in rows[1] and "0.1000" in rows[1] and rows[1].endswith("a-task")


def test_chart_draws_bars_in_procedure_colours() -> None:
    img = activation_chart(ACTS, PROCS)
    assert img.ndim == 3 and img.shape[2] == 3
    blue = (img == (180, 119, 31)).all(axis=2).sum()
    orange = (img == (14, 127, 255)).all(axis=2).sum()
    assert blue > orange > 0  # the a-task bars are taller than the one small b-task bar
