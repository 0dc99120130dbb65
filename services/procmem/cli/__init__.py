"""The ``procmem`` command: one console script, one module per subcommand.

Each module ``procmem/cli/<verb>.py`` exposes ``register(subparsers)``, which adds its parser and
sets ``func`` to a callable taking the parsed args and returning an exit code. Modules are
found by name, so adding a command never edits this file; their top-level imports stay light
(heavy libraries are imported inside ``func``), which keeps ``procmem --help`` fast.
"""

from __future__ import annotations

from procmem.runtime import one_blas_thread

one_blas_thread()  # before numpy is first imported anywhere

import argparse  # noqa: E402
import importlib  # noqa: E402
import logging  # noqa: E402
import os  # noqa: E402
import pkgutil  # noqa: E402
import sys  # noqa: E402

from procmem import __version__, settings  # noqa: E402
from procmem.cli._parser import USAGE_ERROR, Parser  # noqa: E402
from procmem.errors import ProcmemError  # noqa: E402
from procmem.runtime import keep_heap  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    """The full parser, with every subcommand module found in this package."""
    parser = Parser(
        prog="procmem",
        description="Robots that learn procedures by watching people (RGB-D, Zenoh, EM-ART).",
        epilog="Exit status: 0 done; 1 a runtime failure (the bus, a process, a stall); 2 a usage or "
        "input error (a flag, setting, config file, model, database or recording): running it "
        "again unchanged fails the same way.",
    )
    parser.add_argument("--version", action="version", version=f"procmem {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    parser.add_argument(
        "--log-level", default=settings.log_level(), help="logging level (default $PROCMEM_LOG or info)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_") or "_" in info.name and info.name.split("_")[0] in ("eval", "bench"):
            continue
        importlib.import_module(f"{__name__}.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse, dispatch, and turn procmem's own errors into one line on stderr."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.debug else getattr(logging, str(args.log_level).upper(), logging.INFO),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return USAGE_ERROR
    keep_heap()
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a reader that left shows here, not as an error at interpreter exit
        return code
    except ProcmemError as exc:
        if args.debug:
            raise
        print(f"procmem: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # ``procmem eval ... | head``: the reader left, nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
