"""Every command meets bad input the same way: one line on stderr, exit status 2, no traceback.

Each subcommand gets an unknown flag, and each file or folder it takes gets a missing path, a
directory, an empty file and a garbage file (where that is wrong for it). The commands run in this
process (``procmem.cli.main``), so an exception that escapes fails the test with its traceback;
``tests/services`` and ``tests/recording`` run the same errors as real processes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from procmem.cli import build_parser, main
from procmem.errors import BAD_INPUT

NOBODY = "tcp/127.0.0.1:1"
"""An endpoint nothing listens on: a command that connects before checking its input fails the test."""
KINDS = ("missing", "directory", "empty", "garbage")
OUTPUTS = ("directory",)
"""Where a command writes a file, only a directory is wrong (a missing file is created, a file replaced)."""


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(actions[0].choices) if actions else {}


def leaves() -> list[tuple[str, ...]]:
    """Every runnable command line: ``("eval", "plane")``, ``("run", "memory")``, ..."""
    from procmem.services import PROCESSES

    out: list[tuple[str, ...]] = []
    for name, p in _subcommands(build_parser()).items():
        nested = list(_subcommands(p))
        if name == "run":
            out += [("run", process) for process in PROCESSES]
        elif nested:
            out += [(name, what) for what in nested]
        else:
            out.append((name,))
    return out


COMMANDS = leaves()

CUE = "recordings/cue/sort-toys-cue1.mcap"
HRT1 = (
    "tests/fixtures/hrt1/task_1_4s",
    "--color",
    "rgb/*.jpg",
    "--depth",
    "depth/*.png",
    "--fx",
    "574",
    "--fy",
    "574",
    "--cx",
    "320",
    "--cy",
    "240",
)
"""Real frames in the fixtures, for the flags after the folder."""

FILE_ARGS: list[tuple[tuple[str, ...], tuple[str, ...]]] = [
    # (command line with {F} for the path, the kinds of path that are wrong there)
    (("demo", "--compose", "{F}", "--out", "{T}/demo"), ("missing", "directory", "empty", "garbage")),
    (("demo", "--recordings", "{F}", "--out", "{T}/demo"), ("missing", "empty", "garbage")),
    (("up", "-f", "{F}", "--dry-run"), KINDS),
    (("info", "{F}"), KINDS),
    (("replay", "{F}", "-e", NOBODY), KINDS),
    (("record", "-o", "{F}", "-e", NOBODY, "--duration", "0.1"), OUTPUTS),
    (("sim", "--scenario", "random", "--executions", "1", "--out", "{F}"), OUTPUTS),
    (("sim", "--contact-sheet", "{F}"), OUTPUTS),
    (("schemas", "--write", "{F}"), ("empty", "garbage")),
    (("import", "tum", "{F}", "-o", "{T}/x.mcap"), KINDS),
    (("import", "pairs", "{F}", "-o", "{T}/x.mcap"), KINDS),
    (("import", "frames", "{F}", "-o", "{T}/x.mcap"), KINDS),
    (("import", "rosbag2", "{F}", "-o", "{T}/x.mcap"), KINDS),
    (("import", "tum", "tests/fixtures/tum", "-o", "{F}"), OUTPUTS),
    (("train", "--recordings", "{F}", "--out", "{T}/m.npz"), KINDS),
    (("eval", "executions", "--recordings", "{F}"), KINDS),
    (("eval", "perception", "--recordings", "{F}"), KINDS),
    (("eval", "perception", "--recordings", "recordings/cue/sort-toys-cue1.mcap", "--model", "{F}"), KINDS),
    (
        (
            "eval",
            "plane",
            "{F}",
            "--color",
            "*.png",
            "--depth",
            "*.png",
            "--fx",
            "500",
            "--fy",
            "500",
            "--cx",
            "160",
            "--cy",
            "120",
        ),
        KINDS,
    ),
    (("eval", "plane", *HRT1, "--camera", "{F}"), KINDS),
    (("eval", "plane", *HRT1, "--truth", "{F}"), KINDS),
    (("eval", "plane", *HRT1, "--skin", "{F}"), KINDS),
    (("eval", "plane", *HRT1, "--out", "{F}"), ("empty", "garbage")),
    (("import", "frames", *HRT1, "--camera", "{F}", "-o", "{T}/x.mcap"), KINDS),
    (("import", "frames", *HRT1, "-o", "{F}"), OUTPUTS),
    (("teach", "{F}", "--acted-on", "toy", "-o", "{T}/m.npz"), KINDS),
    (("teach", CUE, "--acted-on", "toy", "--model", "{F}", "-o", "{T}/m.npz"), KINDS),
    (("teach", CUE, "--acted-on", "toy", "--skin", "{F}", "-o", "{T}/m.npz"), KINDS),
    (("teach", CUE, "--acted-on", "toy", "-o", "{F}"), OUTPUTS),
    (("executions", "{F}"), KINDS),
    (("executions", CUE, "--model", "{F}"), KINDS),
    (("executions", CUE, "--skin", "{F}"), KINDS),
    (("executions", CUE, "--contact-sheet", "{F}"), OUTPUTS),
    (("eval", "executions", "--recordings", CUE, "--source", "perception", "--model", "{F}"), KINDS),
    (("eval", "skin", "--data", "{F}"), KINDS),
    (("eval", "memory", "--dataset", "cad120", "--data", "{F}"), KINDS),
    (("eval", "memory", "--dataset", "captaincook4d", "--data", "{F}"), KINDS),
    (("memory", "export", "--db", "{F}", "-o", "{T}/m.json"), ("missing", "directory", "empty", "garbage")),
    (("memory", "import", "{F}", "--db", "{T}/m.sqlite3"), KINDS),
    (("export", "ros2", "{F}", "-o", "{T}/bag"), KINDS),
    (("export", "foxglove", "{F}", "-o", "{T}/x.mcap"), KINDS),
    (("certs", "{F}"), ("empty", "garbage")),
    (("run", "memory", "--db", "{F}", "-e", NOBODY), ("directory", "empty", "garbage")),
    (("run", "memory", "--params", "{F}", "--db", "{T}/m.sqlite3", "-e", NOBODY), KINDS),
    (("run", "recognition", "--model", "{F}", "-e", NOBODY), KINDS),
    (("run", "segmentation", "--skin", "{F}", "-e", NOBODY), KINDS),
    (("run", "capture", "--source", "mcap:{F}", "-e", NOBODY), KINDS),
    (("run", "capture", "--source", "tum:{F}", "-e", NOBODY), KINDS),
    (("run", "router", "-c", "{F}", "-l", "tcp/127.0.0.1:0"), KINDS),
    (("watch", "-c", "{F}", "-e", NOBODY), KINDS),
    (("health", "memory", "-c", "{F}", "-e", NOBODY), KINDS),
]


def make(kind: str, folder: Path) -> Path:
    path = folder / f"{kind}.input"
    if kind == "directory":
        path.mkdir()
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "garbage":
        path.write_bytes(bytes(range(256)) * 9)
    return path


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """``procmem ARGV`` in this process: its exit status and what it wrote to stderr."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code if isinstance(exc.code, int) else 1
    return code, capsys.readouterr().err


def assert_one_line(code: int, err: str, argv: list[str]) -> None:
    lines = err.strip().splitlines()
    assert code == BAD_INPUT, (argv, code, err)
    assert len(lines) == 1 and ": error: " in lines[0] and "Traceback" not in err, (argv, err)


def test_every_command_is_covered() -> None:
    assert len(COMMANDS) > 30
    covered = {
        argv[:2] if argv[0] in ("run", "eval", "import", "export", "memory") else argv[:1]
        for argv, _ in FILE_ARGS
    }
    takes_files = {
        c
        for c in COMMANDS
        if c[0] in ("demo", "up", "info", "replay", "record", "sim", "train", "teach", "executions")
    }
    assert takes_files <= covered


@pytest.mark.filterwarnings("error::UserWarning", "error::RuntimeWarning")
@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_an_unknown_flag_is_one_line(command: tuple[str, ...], capsys: pytest.CaptureFixture[str]) -> None:
    argv = [*command, "--no-such-flag"]
    assert_one_line(*run(argv, capsys), argv)


@pytest.mark.filterwarnings(
    "error::UserWarning", "error::RuntimeWarning"
)  # a warning would be a second line on stderr
@pytest.mark.parametrize(
    ("template", "kind"),
    [(t, k) for t, kinds in FILE_ARGS for k in kinds],
    ids=lambda v: " ".join(v) if isinstance(v, tuple) else v,
)
def test_a_bad_file_is_one_line(
    template: tuple[str, ...], kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = make(kind, tmp_path)
    argv = [a.replace("{F}", str(path)).replace("{T}", str(tmp_path)) for a in template]
    assert_one_line(*run(argv, capsys), argv)
