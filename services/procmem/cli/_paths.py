"""Where a command is told to write: checked before any work, so a bad path is one line at once."""

from __future__ import annotations

from pathlib import Path

from procmem.errors import ConfigError


def output_file(path: str | Path, flag: str) -> Path:
    """A file to (over)write: not a folder, and its folder exists."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(flag, str(p), "is a folder; give a file name")
    if not p.parent.is_dir():
        raise ConfigError(flag, str(p), f"its folder {p.parent} does not exist")
    return p


def output_folder(path: str | Path, flag: str) -> Path:
    """A folder to write into (made if missing): not an existing file."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(flag, str(p), "is a file; give a folder")
    return p
