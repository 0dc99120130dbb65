"""The same demonstration at any frame rate, and through dropped frames, gives the same executions
(renders through the real segmentation, recognition and voting services, in-process)."""

from __future__ import annotations

import json
import subprocess

import pytest

from procmem.cli.eval_executions import perception_services
from procmem.cli.eval_matrix import Cell, evaluate
from procmem.core.tasks import TASKS
from procmem.core.voting import DEFAULT_MIN_DURATION_S, DEFAULT_WINDOW_S
from tests.conftest import procmem_cmd

PARAMS = {"window_s": DEFAULT_WINDOW_S, "min_duration_s": DEFAULT_MIN_DURATION_S}
SEED = 7
"""Not a tuning or evaluation seed (docs/perception.md)."""


@pytest.fixture(scope="module", autouse=True)
def _perception() -> None:
    import procmem.cli.eval_matrix as matrix

    matrix._BUILD = perception_services(None)


def executions(task: str, cell: Cell) -> list[tuple[str, str]]:
    row = evaluate((cell, SEED, task, PARAMS))
    return [tuple(lab) for lab, _, _ in row["executions"]]  # type: ignore[misc]


@pytest.mark.slow
@pytest.mark.parametrize("task", ["pour-bottle", "toast-bread"])
def test_the_same_demonstration_at_10_and_30_fps_gives_the_same_executions(task: str) -> None:
    at10 = executions(task, Cell(10, 0))
    assert at10 == list(TASKS[task])
    assert executions(task, Cell(30, 0)) == at10


@pytest.mark.slow
def test_dropped_frames_and_distractors_change_nothing() -> None:
    assert executions("sort-toys", Cell(30, 2, 0.2)) == list(TASKS["sort-toys"])


@pytest.mark.slow
def test_eval_matrix_prints_every_cell_and_bad_arguments_are_one_line() -> None:
    done = subprocess.run(
        procmem_cmd("eval", "matrix", "--seeds", str(SEED), "--cells", "10:0", "--json"),
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    (cell,) = report["cells"]
    assert (cell["fps"], cell["distractors"], cell["drop"], cell["recordings"]) == (10, 0, 0, len(TASKS))
    assert 0 <= cell["exact"] <= len(TASKS) and 0 <= cell["edit"] <= 1
    assert len(cell["failures"]) == len(TASKS) - cell["exact"]
    for args in (["--seeds", "9-3"], ["--seeds", "1", "--cells", "90:0"], ["--seeds", "1", "--window", "5"]):
        done = subprocess.run(
            procmem_cmd("eval", "matrix", *args), capture_output=True, text=True, timeout=60
        )
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
        assert done.stderr.startswith("procmem: error:")
