"""The voting flags, shared by ``procmem run voting`` and the eval commands (light: no numpy)."""

from __future__ import annotations

import argparse
from typing import Any

from procmem.core.voting import DEFAULT_MIN_DURATION_S, DEFAULT_WINDOW_S
from procmem.errors import ConfigError


def add_voting_args(parser: argparse.ArgumentParser) -> None:
    """``--window-s`` and ``--min-duration-s`` (defaults: the service's), and the frame-count
    flags they replace, which fail with one line naming their replacement."""
    parser.add_argument(
        "--window-s",
        type=float,
        default=DEFAULT_WINDOW_S,
        metavar="SECONDS",
        help=f"majority window centred on each frame (default {DEFAULT_WINDOW_S})",
    )
    parser.add_argument(
        "--min-duration-s",
        type=float,
        default=DEFAULT_MIN_DURATION_S,
        metavar="SECONDS",
        help=f"shortest execution, first to last frame; shorter runs are noise (default {DEFAULT_MIN_DURATION_S})",
    )
    for old, new in (("--window", "--window-s"), ("--min-frames", "--min-duration-s")):
        parser.add_argument(old, action=_Replaced, new=new, help=argparse.SUPPRESS)


class _Replaced(argparse.Action):
    """A frame-count flag from before voting worked in seconds: one clear line, exit 1."""

    def __init__(self, option_strings: list[str], dest: str, new: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs="?", **kwargs)
        self.new = new

    def __call__(self, parser: Any, namespace: Any, values: Any, option_string: str | None = None) -> None:
        example = DEFAULT_WINDOW_S if self.new == "--window-s" else DEFAULT_MIN_DURATION_S
        reason = f"voting durations are in seconds of capture time now: give {self.new} SECONDS (e.g. {self.new} {example})"
        namespace.replaced_voting_flag = ConfigError(str(option_string), values, reason)


def voting_params(args: argparse.Namespace) -> dict[str, float]:
    """``window_s`` and ``min_duration_s`` from flags ``add_voting_args`` declared; ConfigError
    when an old frame-count flag was given (raised here, so it is one line from any command)."""
    replaced = getattr(args, "replaced_voting_flag", None)
    if replaced is not None:
        raise replaced
    return {"window_s": args.window_s, "min_duration_s": args.min_duration_s}
