"""Commands with sub-commands contributed by separate modules (``eval_*.py``, ``bench_*.py``)."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
from typing import Any


def register_family(sub: Any, verb: str, help_text: str) -> argparse.ArgumentParser:
    """Add ``procmem <verb> <what>``, one ``what`` per module named ``<verb>_<what>.py``."""
    from procmem import cli

    parser = sub.add_parser(verb, help=help_text, description=help_text)
    family = parser.add_subparsers(dest=f"{verb}_what", metavar="WHAT")
    for info in sorted(pkgutil.iter_modules(cli.__path__), key=lambda m: m.name):
        if info.name.startswith(f"{verb}_"):
            importlib.import_module(f"procmem.cli.{info.name}").register(family)
    return parser
