"""keep_heap's malloc parameters are ones glibc accepts (every procmem command sets them at start).

What they buy (no page faults per frame in the services) is measured by ``procmem bench pipeline``.
"""

from __future__ import annotations

import platform
import subprocess
import sys

import pytest

from tests.conftest import ROOT

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"


@pytest.mark.skipif(not GLIBC, reason="mallopt is glibc's")
def test_glibc_accepts_the_parameters() -> None:
    code = "from procmem.runtime import keep_heap; print(keep_heap())"
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": str(ROOT / "services")},
    ).stdout
    assert out.strip() == "True"
