"""``procmem certs``: what the folder holds, what a second run keeps, and the ACL's grants."""

from __future__ import annotations

import json
import stat
import subprocess
from pathlib import Path

import pytest
from cryptography import x509

from procmem.errors import ConfigError
from procmem.secure import acl
from procmem.secure.certs import common_name
from procmem.secure.config import write_deployment
from procmem.wire import keys
from tests.conftest import procmem_cmd

SERVICES = ("segmentation", "recognition", "voting", "memory")


def _load(path: Path) -> dict:  # the generated files are JSON with one comment line on top
    return json.loads(path.read_text().split("\n", 1)[1])


def test_every_identity_gets_a_certificate_signed_by_the_ca(tmp_path: Path) -> None:
    write_deployment(tmp_path, ("app", "dashboard"))
    ca = x509.load_pem_x509_certificate((tmp_path / "ca.pem").read_bytes())
    for identity in ("router", "capture", *SERVICES, "monitor", "app", "dashboard"):
        cert = x509.load_pem_x509_certificate((tmp_path / f"{identity}.pem").read_bytes())
        cert.verify_directly_issued_by(ca)
        assert common_name(tmp_path / f"{identity}.pem") == identity
        assert stat.S_IMODE((tmp_path / f"{identity}.key").stat().st_mode) == 0o600
    san = x509.load_pem_x509_certificate((tmp_path / "router.pem").read_bytes()).extensions
    names = san.get_extension_for_class(x509.SubjectAlternativeName).value
    assert set(names.get_values_for_type(x509.DNSName)) == {"localhost", "router"}
    assert [str(ip) for ip in names.get_values_for_type(x509.IPAddress)] == ["127.0.0.1"]


def test_a_second_run_keeps_the_ca_and_adds_an_app(tmp_path: Path) -> None:
    write_deployment(tmp_path, ("app",))
    before = {p.name: p.read_bytes() for p in tmp_path.glob("*.pem")}
    lines = write_deployment(tmp_path, ("arm",))
    assert lines[0].startswith("kept the CA")
    assert all((tmp_path / name).read_bytes() == data for name, data in before.items())
    subjects = {s["id"] for s in _load(tmp_path / "router.json5")["access_control"]["subjects"]}
    assert {"app", "arm"} <= subjects


def test_new_router_hosts_reissue_only_the_router_certificate(tmp_path: Path) -> None:
    write_deployment(tmp_path, ("app",))
    app = (tmp_path / "app.pem").read_bytes()
    write_deployment(tmp_path, (), hosts=("10.0.0.5",))
    ext = x509.load_pem_x509_certificate((tmp_path / "router.pem").read_bytes()).extensions
    names = ext.get_extension_for_class(x509.SubjectAlternativeName).value
    assert [str(ip) for ip in names.get_values_for_type(x509.IPAddress)] == ["10.0.0.5"]
    assert (tmp_path / "app.pem").read_bytes() == app


@pytest.mark.parametrize("name", ["memory", "Bad Name", "../x"])
def test_an_app_may_not_take_a_service_name_or_a_path(tmp_path: Path, name: str) -> None:
    with pytest.raises(ConfigError):
        write_deployment(tmp_path, (name,))


@pytest.mark.slow
def test_the_cli_says_what_it_made_and_fails_in_one_line(tmp_path: Path) -> None:
    done = subprocess.run(
        procmem_cmd("certs", str(tmp_path / "c")), capture_output=True, text=True, check=True
    )
    assert "certs: made the CA" in done.stdout
    bad = subprocess.run(
        procmem_cmd("certs", str(tmp_path / "c"), "--app", "memory"), capture_output=True, text=True
    )
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1
    assert bad.stderr.startswith("procmem: error: ")


def test_services_are_granted_what_their_classes_declare() -> None:
    ns = "n"
    memory = acl.service_grants("memory", ns)
    assert memory["serve"] == (keys.ack_key(ns, "memory"), keys.memory_key(ns))
    assert keys.TASK_RECOGNIZED.key(ns) in memory["publish"]
    assert f"procmem/{ns}/execution/**" in memory["subscribe"]
    for name in SERVICES[:-1]:
        grants = acl.service_grants(name, ns)
        assert grants["serve"] == (keys.ack_key(ns, name),)
        assert grants["token"] == (keys.alive_key(ns, name),)
    assert acl.app_grants(ns) == {
        "subscribe": (keys.TASK_RECOGNIZED.key(ns), keys.PROCEDURE_LEARNED.key(ns)),
        "query": (keys.memory_key(ns),),
    }
