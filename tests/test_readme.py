"""The README shows what the code does: its key table, its app examples and its test command."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import ROOT, procmem_cmd

README = (ROOT / "README.md").read_text()


def test_key_table_is_the_one_the_code_declares() -> None:
    table = subprocess.run(
        procmem_cmd("keys", "--markdown"), capture_output=True, text=True, check=True
    ).stdout
    assert table.strip() in README


def test_app_examples_are_shown_exactly() -> None:
    for name in ("subscribe_task.py", "query_memory.py"):
        assert (ROOT / "examples" / name).read_text().strip() in README, name


def test_ci_runs_the_readme_test_command() -> None:
    """CI runs the README's test command in two halves (lint and type checks between), installing once."""
    install = "python3 -m venv .venv && .venv/bin/pip install --quiet -e '.[test]'"
    tests = ".venv/bin/python -m pytest -q"
    assert f"{install} && {tests}" in README
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert ci.count(install) == 1 and ci.count(tests) == 1
    assert ci.index(install) < ci.index(tests)
    assert next(line for line in ci if "pytest" in line) == tests  # the first pytest command is the README's


@pytest.mark.slow
def test_the_fast_loop_selects_the_tests_not_marked_slow() -> None:
    """The README's fast loop, collected: it runs a part of the suite, and none of the slow tests."""
    fast = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-m", "not slow", "--collect-only"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    every = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "--collect-only"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert 'pytest -q -m "not slow"' in README
    count = [int(r.stdout.strip().splitlines()[-1].split("/")[0].split()[0]) for r in (fast, every)]
    assert 0 < count[0] < count[1], (fast.stdout[-300:], every.stdout[-300:])
    assert "test_demo_learns" not in fast.stdout
