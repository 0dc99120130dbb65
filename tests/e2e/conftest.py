"""A whole pipeline (router + the five services from compose.yaml) for the end-to-end tests."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from procmem.bus import BusConfig
from procmem.launcher import Camera
from tests.conftest import ROOT, free_port


@dataclass
class Pipeline:
    """A running pipeline: connect with ``cfg``; ``log`` holds the services' prefixed output;
    ``launcher`` supervises its processes (tests kill them through it)."""

    cfg: BusConfig
    port: int
    log: io.StringIO
    launcher: Any


@contextlib.contextmanager
def launched(
    folder: Path, scale: dict[str, int] | None = None, cameras: Sequence[Camera] = ()
) -> Iterator[Pipeline]:
    """Start a fresh pipeline (empty memory in ``folder``; ``scale``: replicas, as ``procmem up
    --scale``; ``cameras``: one per camera, as ``procmem up --camera``) on a free port; stop it on exit."""
    from procmem.launcher import Launcher
    from procmem.workflows.demo import pipeline_env

    port = free_port()
    folder.mkdir(parents=True, exist_ok=True)
    db = folder / "memory.sqlite3"
    env = pipeline_env(port, db)
    log = io.StringIO()
    with Launcher(
        ROOT / "compose.yaml", env=env, output=log, timeout_s=120, scale=scale, cameras=cameras
    ) as up:
        yield Pipeline(BusConfig(connect=(f"tcp/127.0.0.1:{port}",)), port, log, up)


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Pipeline]:
    """One pipeline shared by a test module (its memory accumulates across the module's tests)."""
    with launched(tmp_path_factory.mktemp("memory")) as p:
        yield p


RECORDINGS = ROOT / "recordings"


def recording(name: str) -> Path:
    path = RECORDINGS / name
    assert path.exists(), path
    return path
