"""The README's "Real RGB-D" recipe runs as written, on the HRT1 fixture: a few frames of each real
recording in the data's own layout (``D=tests/fixtures/hrt1``, as the README says), from a folder
like the repository's root, the demo on a free port. What it is for: the real recordings import,
the toy is taught, the executions come out well-formed, and the memory learns sort-toys from the
real demonstration (the accuracy on the full recordings is docs/perception.md's)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from procmem.core.tasks import TASKS
from procmem.persistence.models import DEFAULT_MODEL, load_model
from procmem.recording.reader import open_recording
from tests.conftest import ROOT, free_port
from tests.images import imread

pytestmark = pytest.mark.slow
SECTION = "## Real RGB-D"
DATA = "D=tests/fixtures/hrt1"
ROW = re.compile(
    r"^(\w+):(\w+) +frames (\d+)-(\d+) +(\d+\.\d\d)-(\d+\.\d\d) s +\((\d+) frames, vote share (\S+)\)$"
)
"""A line of ``procmem executions``: object:action, frame seqs, seconds from the first frame."""


def recipe() -> list[str]:
    readme = (ROOT / "README.md").read_text()
    section = readme.split(SECTION, 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```sh\n(.*?)```", section, flags=re.S)
    assert block is not None
    return block.group(1).strip().splitlines()


def test_the_recipe_reads_the_data_folder_from_one_variable() -> None:
    lines = recipe()
    assert lines[0] == "D=../shared/data/hrt1-pickplace"
    assert sum("$D/" in line for line in lines) == 2 and not any("shared" in line for line in lines[1:])


def test_the_recipe_runs_as_written_on_the_fixture(tmp_path: Path) -> None:
    for name in ("recordings", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    port = str(free_port())
    lines = [DATA, *recipe()[1:]]
    script = "\n".join(
        line.replace("procmem demo ", f"procmem demo --port {port} ") for line in ["set -eu", *lines]
    )
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        ["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, f"{done.stdout}\n{done.stderr}"
    real = tmp_path / "real"
    fixture = ROOT / "tests/fixtures/hrt1"

    # imported: every fixture frame, the demonstration between its marks, the cue after a reset
    for path, folder in (
        ("train/sort-toys-real.mcap", "task_1_4s"),
        ("cue/sort-toys-cue3.mcap", "task_2_4s"),
    ):
        with open_recording(real / path) as rec:
            keys = [m.key.rsplit("/", 1)[-1] for m in rec.messages()]
        assert keys.count("frame") == len(list((fixture / folder / "rgb").glob("*.jpg")))
        assert keys[0] == "control" and (keys[-1] == "control") == path.startswith("train")

    # taught: the toy from the real demonstration, every bundled class kept
    base, taught = load_model(DEFAULT_MODEL), load_model(real / "toy.npz")
    assert [str(c) for c in taught.objects.classes_] == [str(c) for c in base.objects.classes_]
    assert len(taught.objects.coef_) == len(base.objects.coef_) + 1  # one more detector: the real toy
    assert "toy: " in done.stdout

    # executions: rows in order, inside the cue, the last line their sequence
    out = done.stdout.splitlines()
    start = next(i for i, line in enumerate(out) if ROW.match(line))
    rows = [m for line in out[start:] if (m := ROW.match(line))]
    assert rows, done.stdout
    sequence = out[start + len(rows)]
    assert sequence == " ".join(f"{m[1]}:{m[2]}" for m in rows)
    cue_frames = len(list((fixture / "task_2_4s/rgb").glob("*.jpg")))
    for m in rows:
        first, last, frames = int(m[3]), int(m[4]), int(m[7])
        assert 0 <= first <= last < cue_frames and frames == last - first + 1 and 0.5 <= float(m[8]) <= 1
        assert float(m[5]) == pytest.approx(first / 10) and float(m[6]) == pytest.approx(
            last / 10
        )  # --fps 10
        assert m[1] in [str(c) for c in taught.objects.classes_] and m[2] in {
            a for task in TASKS.values() for _, a in task
        }
    assert all(int(b[3]) > int(a[4]) for a, b in zip(rows, rows[1:], strict=False))
    sheet = imread(real / "run.jpg")
    assert sheet is not None and sheet.shape[1] == 4 * 400

    # the demo: the memory learned sort-toys from the real demonstration, with the taught toy
    result = json.loads((real / "demo/result.json").read_text())
    assert set(result["learned"]) == set(TASKS)
    learned = result["learned"]["sort-toys"]
    assert learned["demonstrations"] == 1 and learned["sequence"]
    assert all(obj == "toy" for obj, _ in learned["sequence"])
