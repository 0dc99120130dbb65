"""``procmem demo`` away from the checkout: from another directory, and from an installed wheel.

The wheel is built from the project's files in a scratch copy and installed into a fresh venv
that sees this venv's dependencies but not the checkout, then run from an empty directory: it
must find its compose file in the package and render the recordings it needs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from procmem.workflows import bundle
from tests.conftest import ROOT, free_port

RECORDINGS = ROOT / "recordings"


def test_from_another_directory_the_checkout_and_package_supply_the_inputs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert bundle.recordings_folder(None, tmp_path / "out", print) == RECORDINGS
    compose = bundle.compose_file(None)
    assert compose.read_text() == (ROOT / "compose.yaml").read_text() and compose.parent.name == "procmem"
    assert bundle.compose_file(Path("mine.yaml")) == Path("mine.yaml")


@pytest.mark.slow
def test_the_render_specs_are_the_readme_commands_and_render_the_bundled_files(tmp_path: Path) -> None:
    import shlex

    from procmem.cli import build_parser
    from procmem.cli.sim import sim_config, write_simulation

    readme = (RECORDINGS / "README.md").read_text()
    commands = {
        shlex.split(cmd)[-1].removeprefix("recordings/"): cmd
        for cmd in (line.split("`")[-2] for line in readme.splitlines() if "`procmem sim " in line)
    }
    specs = bundle.demo_recordings()
    assert set(specs) == {p for p in commands if p.startswith(("train/", "cue/"))}
    for path, cfg in specs.items():
        assert sim_config(build_parser().parse_args(shlex.split(commands[path])[1:])) == cfg, path
    for path in ("train/sort-toys-2.mcap", "cue/pour-bottle-cue1.mcap"):
        write_simulation(specs[path], tmp_path / "x.mcap")
        assert (tmp_path / "x.mcap").read_bytes() == (RECORDINGS / path).read_bytes(), path


def wheel_venv(tmp: Path) -> Path:
    """A venv with procmem installed from a freshly built wheel; dependencies from this venv."""
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "compose.yaml"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(
        ROOT / "services",
        src / "services",
        symlinks=True,
        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"),
    )
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check"]
    subprocess.run(
        [*pip, "wheel", "--quiet", "--no-deps", "-w", str(tmp / "dist"), str(src)],
        check=True,
        capture_output=True,
    )
    (wheel,) = (tmp / "dist").glob("procmem-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    subprocess.run(
        [*pip, "install", "--quiet", "--no-deps", "--target", site, str(wheel)],
        check=True,
        capture_output=True,
    )
    (Path(site) / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return python


@pytest.mark.slow
def test_from_an_installed_wheel_it_renders_its_recordings_and_runs(tmp_path: Path) -> None:
    python = wheel_venv(tmp_path)
    where = subprocess.run(
        [python, "-c", "import procmem; print(procmem.__file__)"], capture_output=True, text=True, check=True
    )
    assert where.stdout.startswith(str(tmp_path / "venv")), where.stdout
    home = tmp_path / "home"
    home.mkdir()
    out = home / "procmem-demo"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}

    def demo() -> subprocess.CompletedProcess[str]:
        cmd = [str(python), "-m", "procmem", "demo", "--port", str(free_port())]
        r = subprocess.run(cmd, cwd=home, env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
        return r

    r = demo()
    assert f"rendering the 24 demo recordings into {Path('procmem-demo') / 'recordings'}" in r.stdout
    assert f"from {tmp_path / 'venv'}" in r.stdout  # the compose file installed with the package
    assert "4 procedures learned; " in r.stdout and "/12 cues recognised as their task" in r.stdout
    for path in bundle.demo_recordings():
        assert (out / "recordings" / path).read_bytes() == (RECORDINGS / path).read_bytes(), path
    first = (out / "result.json").read_text()
    assert "using the demo recordings rendered earlier" in demo().stdout
    assert (out / "result.json").read_text() == first  # the same recordings, the same bytes
