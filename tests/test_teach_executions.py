"""``procmem executions`` and ``procmem teach`` as processes, on a bundled demonstration."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from procmem.core.tasks import TASKS
from procmem.persistence.models import DEFAULT_MODEL, load_model
from tests.conftest import ROOT, procmem_cmd
from tests.images import imread

pytestmark = pytest.mark.slow
DEMO = ROOT / "recordings/train/sort-toys-2.mcap"
"""A demonstration perception gets exactly right with the bundled model (docs/voting.md)."""


def procmem(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(procmem_cmd(*args), capture_output=True, text=True, timeout=300)


def test_executions_prints_the_voted_executions_and_draws_a_contact_sheet(tmp_path: Path) -> None:
    sheet = tmp_path / "sheet.png"
    done = procmem("executions", str(DEMO), "--contact-sheet", str(sheet))
    assert done.returncode == 0, done.stderr
    *rows, sequence = done.stdout.strip().splitlines()
    assert sequence == " ".join(f"{o}:{a}" for o, a in TASKS["sort-toys"])
    assert len(rows) == 3 and rows[0].startswith("toy:grasp") and "frames " in rows[0]
    image = imread(sheet)
    assert image is not None and image.shape[1] == 4 * 400  # four cells of 400 pixels per row
    done = procmem("executions", str(DEMO), "--json")
    assert done.returncode == 0, done.stderr
    executions = json.loads(done.stdout)["executions"]
    assert [(e["object"], e["action"]) for e in executions] == list(TASKS["sort-toys"])
    assert all(e["first_seq"] <= e["last_seq"] and 0.5 < e["vote_share"] <= 1 for e in executions)
    assert [e["seq"] for e in executions] == [0, 1, 2]


def test_teach_adds_and_extends_classes_and_keeps_every_other(tmp_path: Path) -> None:
    out = tmp_path / "taught.npz"
    # frame 3: the box stands untouched at [73, 84, 56, 44] (the recording's ground truth)
    done = procmem("teach", str(DEMO), "--acted-on", "plush", "--box", "3:73,84,56,44=crate", "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert "plush: " in done.stdout and "crate: " in done.stdout
    base, taught = load_model(DEFAULT_MODEL), load_model(out)
    old = [str(c) for c in base.objects.classes_]
    assert [str(c) for c in taught.objects.classes_] == [*old, "plush", "crate"]
    assert np.array_equal(taught.objects.coef_[: len(old)], base.objects.coef_)  # every class kept
    assert taught.action_prior is not None and taught.action_prior.shape == (len(old) + 2, 6)
    assert (taught.action_prior[len(old) :] == 1).all()  # never seen acted on: every action weighs 1
    again = tmp_path / "again.npz"
    done = procmem("teach", str(DEMO), "--acted-on", "toy", "--model", str(out), "-o", str(again))
    assert done.returncode == 0, done.stderr
    extended = load_model(again)
    assert len(extended.objects.classes_) == len(old) + 2 and len(extended.objects.coef_) == len(old) + 3
    # a model with taught classes runs through recognition and voting
    done = procmem("executions", str(DEMO), "--model", str(again))
    assert done.returncode == 0 and len(done.stdout.strip().splitlines()) > 1, done.stderr


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ((), "give --acted-on NAME and/or --box"),
        (("--box", "3:1,2,3=x"), "is not SEQ:x,y,w,h=NAME"),
        (("--box", "3:300,220,5,5=x"), "x is seen in 0 frames"),
    ],
)
def test_bad_teaching_is_one_line(tmp_path: Path, args: tuple[str, ...], says: str) -> None:
    done = procmem("teach", str(DEMO), *args, "-o", str(tmp_path / "m.npz"))
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and says in done.stderr, done.stderr
    assert not (tmp_path / "m.npz").exists()


def test_executions_of_a_file_without_frames_is_one_line(tmp_path: Path) -> None:
    for path in (tmp_path / "missing.mcap", ROOT / "README.md"):
        done = procmem("executions", str(path))
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
