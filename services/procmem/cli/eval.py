"""``procmem eval perception|plane|executions|memory``: measure a stage against ground truth."""

from __future__ import annotations

from typing import Any

from procmem.cli._family import register_family


def register(sub: Any) -> None:
    register_family(sub, "eval", "measure a stage against ground truth or real data")
