"""The layering rules, checked: the core never needs the bus or MCAP; ``procmem --help`` stays light."""

from __future__ import annotations

import subprocess
import sys

CORE = (
    "depth",
    "plane",
    "skin",
    "segment",
    "descriptors",
    "classifiers",
    "actions",
    "recognizer",
    "voting",
    "fusion_art",
    "emart",
    "sim",
)


def loaded_after(code: str, modules: tuple[str, ...]) -> list[str]:
    """Which of ``modules`` a fresh interpreter has imported after running ``code``."""
    probe = f"import sys\n{code}\nprint(','.join(m for m in {modules!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return [m for m in out.strip().split(",") if m]


def test_core_imports_neither_zenoh_nor_mcap() -> None:
    code = "\n".join(f"import procmem.core.{name}" for name in CORE)
    assert loaded_after(code, ("zenoh", "mcap", "argparse", "sqlite3")) == []


def test_building_the_cli_imports_no_heavy_library() -> None:
    code = "from procmem.cli import build_parser\nbuild_parser()"
    assert loaded_after(code, ("zenoh", "cv2", "sklearn", "numpy", "mcap")) == []
