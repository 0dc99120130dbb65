"""Several cameras through one deployment (``procmem up --cameras K`` / ``--camera NS=SOURCE``):
compose.yaml loaded once per camera, each camera's services in its own namespace with its own
source and memory database, one router for all."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from procmem.errors import ConfigError
from procmem.launcher import Camera, deployment, parse_cameras
from procmem.launcher.cameras import namespace_of
from tests.conftest import ROOT, procmem_cmd

COMPOSE = ROOT / "compose.yaml"
PIPELINE = ("memory", "voting", "recognition", "segmentation", "capture")
ENV = {"PROCMEM_PORT": "7460", "PROCMEM_DB": "/data/m.sqlite3"}


def test_each_camera_is_a_pipeline_in_its_namespace_through_one_router() -> None:
    cameras = parse_cameras(None, ["left=sim:pour-bottle:1", "right=mcap:x.mcap"])
    project = deployment(COMPOSE, ENV, cameras=cameras)
    # stage by stage, so the captures start together
    assert project.order == ("router", *(f"{ns}/{s}" for s in PIPELINE for ns in ("left", "right")))
    assert project.services["router"].argv[-1] == "tcp/127.0.0.1:7460"
    for ns, source in (("left", "sim:pour-bottle:1"), ("right", "mcap:x.mcap")):
        capture = project.services[f"{ns}/capture"]
        assert capture.argv[-2:] == ("--source", source)
        assert project.services[f"{ns}/memory"].argv[-2:] == ("--db", f"/data/m-{ns}.sqlite3")
        assert capture.depends_on == {"router": "service_healthy", f"{ns}/segmentation": "service_healthy"}
        for service in PIPELINE:
            spec = project.services[f"{ns}/{service}"]
            assert spec.environment["PROCMEM_NAMESPACE"] == ns
            assert spec.healthcheck is not None
            assert (spec.healthcheck.namespace, spec.healthcheck.alive) == (ns, service)
            assert namespace_of(spec.name) == ns
    assert namespace_of("router") is None
    # naming a service selects it in every camera, and one camera's service alone
    assert project.selection(["voting"]) == [
        "router",
        "left/memory",
        "right/memory",
        "left/voting",
        "right/voting",
    ]
    assert project.selection(["right/memory"]) == ["router", "right/memory"]


def test_cameras_k_numbers_the_namespaces_and_scale_applies_to_each() -> None:
    cameras = parse_cameras(2, [])
    assert cameras == [Camera("cam1"), Camera("cam2")]
    project = deployment(COMPOSE, {"PROCMEM_SOURCE": "sim:water-flower:3"}, {"segmentation": 2}, cameras)
    assert project.services["cam2/capture"].argv[-1] == "sim:water-flower:3"
    assert project.services["cam1/memory"].argv[-1] == "procmem-memory-cam1.sqlite3"
    replicas = [f"{ns}/segmentation-{k}" for ns in ("cam1", "cam2") for k in (1, 2)]
    assert project.groups["segmentation"] == tuple(replicas)
    assert project.groups["cam2/segmentation"] == tuple(replicas[2:])
    for name in replicas:
        health = project.services[name].healthcheck
        assert health is not None and health.alive == name.split("/")[1]
    assert project.services["cam1/capture"].depends_on == {
        "router": "service_healthy",
        "cam1/segmentation-1": "service_healthy",
        "cam1/segmentation-2": "service_healthy",
    }


def test_no_cameras_is_the_file_as_before() -> None:
    assert deployment(COMPOSE, ENV).order == ("router", *PIPELINE)


@pytest.mark.parametrize(
    ("count", "specs", "message"),
    [
        (0, [], "--cameras"),
        (None, ["left"], "NS=SOURCE"),
        (None, ["left="], "NS=SOURCE"),
        (None, ["a=x", "a=y"], "namespace of its own"),
        (None, ["a/b=x"], "namespace"),
        (2, ["a=x"], "either"),
    ],
)
def test_bad_cameras_are_config_errors(count: int | None, specs: list[str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_cameras(count, specs)


@pytest.mark.slow
def test_dry_run_prints_every_cameras_plan_and_a_bad_camera_is_one_line(tmp_path: Path) -> None:
    done = subprocess.run(
        procmem_cmd("up", "-f", str(COMPOSE), "--dry-run", "--cameras", "2", "segmentation"),
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 0, done.stderr
    names = [line.split(": ")[0] for line in done.stdout.splitlines()[1:]]
    assert names == ["router", *(f"cam{k}/{s}" for s in PIPELINE[:4] for k in (1, 2))]
    bad = subprocess.run(
        procmem_cmd("up", "-f", str(COMPOSE), "--dry-run", "--camera", "left"),
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "NS=SOURCE" in bad.stderr, bad.stderr
