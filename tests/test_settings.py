"""What the launcher hands the services it starts (they run in the compose file's folder)."""

from __future__ import annotations

from pathlib import Path

import pytest

from procmem.settings import launch_environment


def test_model_files_reach_the_services_as_absolute_paths(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    env = launch_environment({"PROCMEM_MODEL": "real/toy.npz", "PROCMEM_SKIN": "skin/mine.npz", "X": "a/b"})
    assert env == {
        "PROCMEM_MODEL": str(tmp_path / "real/toy.npz"),
        "PROCMEM_SKIN": str(tmp_path / "skin/mine.npz"),
        "X": "a/b",
    }
    for name in ("rule", "histogram"):  # a detector's name is no file
        assert launch_environment({"PROCMEM_SKIN": name}) == {"PROCMEM_SKIN": name}
    assert launch_environment({}) == {}
