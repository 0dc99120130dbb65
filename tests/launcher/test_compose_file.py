"""compose.yaml: valid Compose Specification, and every command is a real ``procmem run`` target."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess

import jsonschema
import pytest
import yaml

from procmem.cli.run import PROCESSES
from procmem.launcher import load_project
from procmem.wire import keys
from tests.conftest import FIXTURES, ROOT, procmem_cmd

COMPOSE = ROOT / "compose.yaml"


@pytest.mark.parametrize(
    "path", [COMPOSE, FIXTURES / "launcher" / "compose.yaml"], ids=["compose", "fixture"]
)
def test_validates_against_the_compose_spec(path) -> None:  # type: ignore[no-untyped-def]
    schema = json.loads((FIXTURES / "compose-spec.json").read_text())
    jsonschema.Draft7Validator(schema).validate(yaml.safe_load(path.read_text()))


def test_the_schema_rejects_a_broken_file() -> None:
    schema = json.loads((FIXTURES / "compose-spec.json").read_text())
    doc = yaml.safe_load(COMPOSE.read_text())
    doc["services"]["memory"]["depends_on"]["router"]["condition"] = "service_ready"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.Draft7Validator(schema).validate(doc)


def docker_and_local_commands() -> list[tuple[str, list[str]]]:
    doc = yaml.safe_load(COMPOSE.read_text())
    out = []
    for name, spec in doc["services"].items():
        out.append((name, spec["command"]))
        if "command" in spec.get("x-procmem", {}):
            out.append((name, spec["x-procmem"]["command"]))
    return out


def test_services_are_the_router_and_the_five_processes() -> None:
    doc = yaml.safe_load(COMPOSE.read_text())
    assert set(doc["services"]) == {"router", *keys.SERVICES}


@pytest.mark.parametrize(("name", "command"), docker_and_local_commands())
def test_every_command_is_a_procmem_run_target(name: str, command: list[str]) -> None:
    assert command[:3] == ["procmem", "run", name]
    assert name in PROCESSES
    assert importlib.util.find_spec(f"procmem.services.{name}") is not None, (
        f"procmem.services.{name} does not exist"
    )


def test_health_dependencies_and_environment() -> None:
    doc = yaml.safe_load(COMPOSE.read_text())
    for name, spec in doc["services"].items():
        assert spec["healthcheck"]["test"] == ["CMD", "procmem", "health", name]
        assert str(spec["restart"]).startswith("on-failure")
        assert {"PROCMEM_NAMESPACE", "PROCMEM_CONNECT", "PROCMEM_QOS"} <= set(spec["environment"])
        if name != "router":
            assert spec["depends_on"]["router"] == {"condition": "service_healthy"}
            assert all(d["condition"] == "service_healthy" for d in spec["depends_on"].values())
            assert spec["environment"]["PROCMEM_CONNECT"] == "tcp/router:7447"
    assert "tcp/0.0.0.0:7447" in doc["services"]["router"]["command"]


def test_local_run_resolves_to_loopback_and_interpolates_the_source() -> None:
    default = load_project(COMPOSE, {})
    assert default.connect == ("tcp/127.0.0.1:7447",)
    assert default.order[0] == "router" and default.order[-1] == "capture"
    assert default.selection(["segmentation"])[-1] == "segmentation"
    assert "capture" not in default.selection(["segmentation"])
    assert default.services["capture"].argv[-2:] == ("--source", "sim:water-flower:1")
    assert default.services["router"].argv[-2:] == ("--listen", "tcp/127.0.0.1:7447")
    for spec in default.services.values():
        assert spec.environment["PROCMEM_CONNECT"] == "tcp/127.0.0.1:7447"
        assert spec.healthcheck is not None and spec.healthcheck.alive == spec.name
    custom = load_project(
        COMPOSE, {"PROCMEM_SOURCE": "mcap:cue.mcap", "PROCMEM_PORT": "7500", "PROCMEM_NAMESPACE": "lab"}
    )
    assert custom.services["capture"].argv[-1] == "mcap:cue.mcap"
    assert custom.services["router"].argv[-1] == "tcp/127.0.0.1:7500"
    assert custom.services["memory"].healthcheck.namespace == "lab"  # type: ignore[union-attr]
    assert custom.connect == ("tcp/127.0.0.1:7500",)


@pytest.mark.slow
def test_dry_run_prints_the_local_plan() -> None:
    done = subprocess.run(
        procmem_cmd("up", "-f", str(COMPOSE), "--dry-run", "voting"),
        capture_output=True,
        text=True,
        timeout=30,
        env={**os.environ, "PROCMEM_PORT": "7999"},
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].endswith("(health watched on tcp/127.0.0.1:7999)")
    assert [line.split(":")[0] for line in lines[1:]] == ["router", "memory", "voting"]
    assert lines[1] == "router: procmem run router --listen tcp/127.0.0.1:7999"
    assert lines[3].endswith("[after router healthy, memory healthy]")


@pytest.mark.slow
def test_dry_run_with_replicas_and_a_service_that_cannot_scale() -> None:
    done = subprocess.run(
        procmem_cmd("up", "-f", str(COMPOSE), "--dry-run", "--scale", "segmentation=2", "capture"),
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 0, done.stderr
    names = [line.split(":")[0] for line in done.stdout.splitlines()[1:]]
    assert names[-3:] == ["segmentation-1", "segmentation-2", "capture"]
    assert done.stdout.splitlines()[-1].endswith(
        "[after router healthy, segmentation-1 healthy, segmentation-2 healthy]"
    )
    bad = subprocess.run(
        procmem_cmd("up", "-f", str(COMPOSE), "--dry-run", "--scale", "voting=2"),
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert "only segmentation" in bad.stderr
