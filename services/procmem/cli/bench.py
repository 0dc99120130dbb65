"""``procmem bench <what>``: benchmarks that print measured figures (never asserted in tests)."""

from __future__ import annotations

from typing import Any

from procmem.cli._family import register_family


def register(sub: Any) -> None:
    register_family(sub, "bench", "run a benchmark and print its figures")
