"""The README's Deploy section runs as written: the secured-bus recipe line by line, the container
recipe by CI, and the several-hosts commands by tests/deploy/test_hosts.py."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

from tests.conftest import ROOT, free_port
from tests.deploy.hosts import ADDRESS, PLACEMENT, PORT

README = (ROOT / "README.md").read_text()
DEPLOY = README[README.index("## Deploy") : README.index("\n## ", README.index("## Deploy") + 1)]


def block_after(marker: str) -> list[str]:
    """The command lines of the first ```sh block after ``marker`` in the Deploy section."""
    start = DEPLOY.index("```sh", DEPLOY.index(marker)) + len("```sh")
    return [line for line in DEPLOY[start : DEPLOY.index("```", start)].splitlines() if line.strip()]


def test_the_secured_bus_recipe_runs_as_written(tmp_path: Path) -> None:
    """Each line as the README has it, from a folder like the repository root, on a free port."""
    port = str(free_port())
    for name in ("recordings", "examples", "compose.yaml"):
        (tmp_path / name).symlink_to(ROOT / name)
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
        "PROCMEM_PORT": port,
        "PROCMEM_CONNECT": f"tls/127.0.0.1:{port}",
        "PROCMEM_DB": str(tmp_path / "memory.sqlite3"),
        "PROCMEM_QOS": "deterministic",
        "PROCMEM_LOG": "warning",
    }
    background: list[subprocess.Popen[bytes]] = []
    outputs = []
    try:
        for line in block_after("**A secured bus**"):
            command = line.replace(":7447", f":{port}")
            if command.endswith("&"):
                background.append(
                    subprocess.Popen(
                        command.rstrip("& "),
                        shell=True,
                        cwd=tmp_path,
                        env=env,
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL,
                        start_new_session=True,
                    )
                )
                continue
            done = subprocess.run(command, shell=True, cwd=tmp_path, env=env, capture_output=True, text=True)
            assert done.returncode == 0, f"{line}\n{done.stdout}{done.stderr}"
            outputs.append(done.stdout)
    finally:
        for proc in background:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(60)
    assert re.match(r"\S+ then \[\[", outputs[-1]), outputs[-1]  # the memory learned and answers the app


def test_ci_runs_the_container_recipe() -> None:
    ci = (ROOT / ".ci" / "run").read_text()
    install, script = block_after("**Containers.**")
    packages = install.split("--no-install-recommends ")[1].split()
    assert all(p in ci for p in packages)
    assert f"\n{script}\n" in ci


def test_the_several_hosts_commands_are_those_the_test_runs() -> None:
    router, service = block_after("**Several hosts.**")
    others = " ".join(f"-e tcp/{a}:{PORT}" for h, a in ADDRESS.items() if h != "perception")
    assert router == f"procmem run router -l tcp/0.0.0.0:{PORT} {others}"
    assert service == f"procmem run {PLACEMENT['perception'][0]}"
