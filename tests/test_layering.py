"""The layering rules, checked (docs/layers.md): the core knows no wire format, bus, files or MCAP;
the wire format needs neither numpy nor zenoh; ``procmem --help`` stays light."""

from __future__ import annotations

import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import procmem
import procmem.core


def loaded_after(code: str, modules: tuple[str, ...]) -> list[str]:
    """Which of ``modules`` a fresh interpreter has imported after running ``code``."""
    probe = f"import sys\n{code}\nprint(','.join(m for m in {modules!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return [m for m in out.strip().split(",") if m]


def core_modules() -> list[str]:
    return [m.name for m in pkgutil.walk_packages(procmem.core.__path__, "procmem.core.")]


def test_the_core_imports_no_wire_format_bus_files_or_recordings() -> None:
    code = "\n".join(f"import {name}" for name in core_modules())
    outside = (
        "procmem.wire",
        "procmem.adapters",
        "procmem.bus",
        "procmem.settings",
        "procmem.persistence",
        "procmem.recording",
        "procmem.services",
        "zenoh",
        "mcap",
        "msgpack",
        "sqlite3",
        "argparse",
    )
    assert len(core_modules()) > 20
    assert loaded_after(code, outside) == []


def test_the_wire_format_needs_neither_numpy_nor_zenoh() -> None:
    code = "import procmem.wire.messages, procmem.wire.codec, procmem.wire.schema, procmem.wire.keys"
    assert loaded_after(code, ("numpy", "zenoh", "cv2", "procmem.core.segment")) == []


def test_building_the_cli_imports_no_heavy_library() -> None:
    code = "from procmem.cli import build_parser\nbuild_parser()"
    assert loaded_after(code, ("zenoh", "cv2", "sklearn", "numpy", "mcap")) == []


def test_only_settings_reads_the_environment() -> None:
    """``procmem.settings`` maps the environment to settings; ``runtime`` only sets thread counts."""
    package = Path(procmem.__file__).parent
    readers = sorted(
        str(p.relative_to(package))
        for p in package.rglob("*.py")
        if re.search(r"os\.environ|os\.getenv|getenv\(", p.read_text())
    )
    assert readers == ["runtime.py", "settings.py"]


def test_services_do_not_import_the_shell() -> None:
    """A service module is a Service: the shell (bus, launcher) runs it, never the reverse."""
    package = Path(procmem.__file__).parent / "services"
    for path in package.glob("*.py"):
        assert not re.search(r"^\s*(from|import) procmem\.(bus|launcher)\b", path.read_text(), re.M), path
