"""The README shows what the code does: its key table, its app examples and its test command."""

from __future__ import annotations

import subprocess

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
    command = (
        "python3 -m venv .venv && .venv/bin/pip install --quiet -e '.[test]' && .venv/bin/python -m pytest -q"
    )
    assert command in README
    assert command in (ROOT / ".ci" / "run").read_text()
