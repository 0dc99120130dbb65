"""The main job as a newcomer runs it: ``procmem demo``, twice, from the repository root.

The second run is on a secured bus (``procmem demo --secure``: mutual TLS, the deny-by-default ACL,
the replay as the camera's identity and the demo as an app's) and must give the same bytes.
``procmem demo -e`` (a pipeline started beforehand) is run by tests/deploy/test_hosts.py and
scripts/container-e2e.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from tests.conftest import ROOT, free_port, procmem_cmd

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds

TASKS = ("water-flower", "pour-bottle", "sort-toys", "toast-bread")
ROW = re.compile(r"^(?P<task>[a-z-]+) +(?P<k>\d)  (?P<values>( +\d\.\d{4})+)  (?P<recognised>\S+)$")


def run_demo(out: Path, *flags: str) -> str:
    proc = subprocess.run(
        procmem_cmd("demo", "--out", str(out), *(flags or ("--port", str(free_port())))),
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout


def rows(stdout: str) -> list[re.Match[str]]:
    return [m for line in stdout.splitlines() if (m := ROW.match(line))]


def test_demo_learns_the_four_tasks_recognises_cues_and_repeats_exactly(tmp_path: Path) -> None:
    first = run_demo(tmp_path / "a")
    for task in TASKS:
        assert re.search(rf"learn .* {task}: .*\(3 demonstrations\)", first), task
    table = rows(first)
    assert {(m["task"], int(m["k"])) for m in table} <= {(t, k) for t in TASKS for k in (1, 2, 3)}
    assert len(table) >= 10  # a cue whose only execution perception misses has no row
    for m in table:
        assert len(m["values"].split()) == 4  # one activation per learned procedure
    correct = int(re.search(r"(\d+)/12 cues recognised", first)[1])  # type: ignore[index]
    assert correct == sum(m["task"] == m["recognised"] for m in table)
    assert "every process stopped" in first
    assert (tmp_path / "a" / "activations.png").stat().st_size > 10_000
    second = run_demo(tmp_path / "b", "--secure", "--port", str(free_port()))
    assert [m.group(0) for m in rows(second)] == [m.group(0) for m in table]
    assert (tmp_path / "b" / "result.json").read_bytes() == (tmp_path / "a" / "result.json").read_bytes()
    assert (tmp_path / "b" / "certs" / "router.json5").exists()
