"""The pipeline on a secured bus, started as the README says: ``procmem certs``, ``procmem up --secure``.

Health checks, the README's example apps and wrong endpoints, all over real TLS sessions. The
demo under ``--secure`` is in tests/e2e/test_demo.py (its second run).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from procmem.bus import Bus, BusConfig
from tests.conftest import ROOT, free_port, procmem_cmd
from tests.e2e.test_examples import check_examples

HEALTH_S = "60"


@dataclass
class Secured:
    certs: Path
    endpoint: str
    cfg: BusConfig
    """A client config for the pipeline (each session picks its identity by its program name)."""


@pytest.fixture(scope="module")
def secured(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Secured]:
    folder = tmp_path_factory.mktemp("secured")
    certs = folder / "certs"
    subprocess.run(procmem_cmd("certs", str(certs)), check=True, capture_output=True)
    port = free_port()
    env = {
        **os.environ,
        "PROCMEM_PORT": str(port),
        "PROCMEM_DB": str(folder / "memory.sqlite3"),
        "PROCMEM_QOS": "deterministic",
        "PROCMEM_LOG": "warning",
    }
    with open(folder / "up.log", "w") as log:
        up = subprocess.Popen(
            procmem_cmd("up", "--secure", str(certs), "segmentation"),
            cwd=ROOT,
            env=env,
            stdout=log,
            stderr=log,
        )
    endpoint = f"tls/127.0.0.1:{port}"
    try:
        health = health_of("segmentation", "--secure", str(certs), "-e", endpoint)
        assert health.returncode == 0, (folder / "up.log").read_text()[-3000:]
        yield Secured(certs, endpoint, BusConfig(connect=(endpoint,), secure=str(certs)))
    finally:
        up.send_signal(signal.SIGTERM)
        up.wait(60)


def health_of(service: str, *flags: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        procmem_cmd("health", service, "--timeout", HEALTH_S, *flags), capture_output=True, text=True
    )


def test_health_takes_the_secured_config_and_nothing_less(secured: Secured) -> None:
    for service in ("router", "memory", "voting", "recognition", "segmentation"):
        ok = health_of(service, "--secure", str(secured.certs), "-e", secured.endpoint)
        assert ok.returncode == 0, ok.stdout + ok.stderr
    without_certificate = subprocess.run(
        procmem_cmd("health", "memory", "--timeout", "3", "-e", secured.endpoint),
        capture_output=True,
        text=True,
    )
    assert without_certificate.returncode == 1
    assert "memory: unhealthy (cannot connect" in without_certificate.stdout


def test_a_secured_bus_refuses_plain_endpoints_in_one_line(secured: Secured) -> None:
    plain = secured.endpoint.replace("tls/", "tcp/")
    done = health_of("memory", "--secure", str(secured.certs), "-e", plain)
    assert done.returncode == 2
    assert (
        done.stderr
        == f"procmem: error: invalid endpoint '{plain}': a secured bus (--secure) takes tls/ endpoints only\n"
    )


def test_up_refuses_a_folder_certs_did_not_make(tmp_path: Path) -> None:
    done = subprocess.run(
        procmem_cmd("up", "--secure", str(tmp_path)), cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 2
    assert done.stderr.startswith("procmem: error: invalid --secure") and done.stderr.count("\n") == 1


def test_the_readme_apps_on_the_secured_bus(secured: Secured) -> None:
    """The examples with the app's config; this test teaches as voting's identity."""
    with Bus(replace(secured.cfg, identity="voting"), "voting") as voting:
        check_examples(voting, secured.endpoint, "-c", str(secured.certs / "app.json5"))
    without = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "query_memory.py"), "-e", secured.endpoint],
        capture_output=True,
        text=True,
    )
    assert without.returncode != 0  # no certificate: no session
