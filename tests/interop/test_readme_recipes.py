"""The README's Foxglove and ROS 2 recipes run as written (their /tmp files go to the test's folder)."""

from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest

from procmem.core.tasks import TASKS
from tests.conftest import ROOT, procmem_cmd

SECTION = "## Foxglove and ROS 2"


def recipes() -> list[str]:
    """The ``procmem`` lines of the section's shell blocks (the install line is the test extra's)."""
    readme = (ROOT / "README.md").read_text()
    section = readme.split(SECTION, 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```sh\n(.*?)```", section, flags=re.S)
    return [line for block in blocks for line in block.splitlines() if line.startswith("procmem ")]


def test_the_section_has_its_recipes() -> None:
    verbs = [line.split()[1:3] for line in recipes()]
    assert ["export", "foxglove"] in verbs and ["import", "rosbag2"] in verbs and ["export", "ros2"] in verbs
    assert any(line.startswith("procmem executions /tmp/") for line in recipes())


@pytest.mark.slow
def test_every_recipe_runs_as_written(tmp_path: Path) -> None:
    out: dict[str, str] = {}
    for line in recipes():
        args = shlex.split(line.replace("/tmp/", f"{tmp_path}/"))[1:]
        r = subprocess.run(procmem_cmd(*args), cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"{line}\n{r.stderr}"
        out[args[0]] = r.stdout
    assert "procmem/default/demo/control" in out["info"]  # info on the imported demonstration
    sequence = " ".join(f"{o}:{a}" for o, a in TASKS["pour-bottle"])
    assert out["executions"].splitlines()[-1] == sequence  # the imported bag's executions
