"""compose.yaml as data: interpolation, x-procmem overrides, environment forms, start order."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

from procmem.errors import BAD_INPUT, ConfigError
from procmem.launcher import LaunchError, interpolate, load_project, parse_scale, scaled
from procmem.launcher.model import ComposeError, Restart, duration_s

ENV = {"SET": "value", "EMPTY": ""}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("${SET}", "value"),
        ("$SET/x", "value/x"),
        ("${UNSET}", ""),
        ("${UNSET:-fallback}", "fallback"),
        ("${EMPTY:-fallback}", "fallback"),
        ("${EMPTY-fallback}", ""),
        ("${UNSET-fallback}", "fallback"),
        ("${SET:-fallback}", "value"),
        ("${SET:+alt}", "alt"),
        ("${EMPTY:+alt}", ""),
        ("${EMPTY+alt}", "alt"),
        ("${UNSET:-${SET}}", "value"),
        ("tcp/127.0.0.1:${PORT:-7447}", "tcp/127.0.0.1:7447"),
        ("$$SET and $${SET}", "$SET and ${SET}"),
        ("cost $$5", "cost $5"),
    ],
)
def test_interpolation(text: str, expected: str) -> None:
    assert interpolate(text, ENV) == expected


def test_required_variable() -> None:
    assert interpolate("${SET:?needed}", ENV) == "value"
    with pytest.raises(LaunchError, match="UNSET.*set me"):
        interpolate("${UNSET:?set me}", ENV)
    with pytest.raises(LaunchError, match="EMPTY"):
        interpolate("${EMPTY:?x}", ENV)
    assert interpolate("${EMPTY?x}", ENV) == ""


def test_durations_and_restart_policies() -> None:
    assert duration_s("1m30s", 0) == 90.0
    assert duration_s("500ms", 0) == 0.5
    assert duration_s(None, 10.0) == 10.0
    with pytest.raises(ConfigError):
        duration_s("ten seconds", 0)
    on_failure = Restart.parse("on-failure:2")
    assert [on_failure.wants(1, n) for n in range(3)] == [True, True, False]
    assert not on_failure.wants(0, 0)
    assert Restart.parse("always").wants(0, 100)
    assert not Restart.parse(None).wants(1, 0)
    assert not Restart.parse("always").wants(2, 0)  # bad input fails the same way again
    with pytest.raises(ConfigError):
        Restart.parse("sometimes")


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "compose.yaml"
    path.write_text(text)
    return path


def test_local_overrides_environment_and_commands(tmp_path: Path) -> None:
    (tmp_path / "common.env").write_text("# comment\nFROM_FILE=1\nSHARED=file\n")
    path = write(
        tmp_path,
        """
x-procmem:
  connect: tcp/127.0.0.1:${PORT:-7447}
  environment: {WHERE: local}
services:
  a:
    image: ignored
    entrypoint: /bin/echo
    command: "hello 'big world'"
    env_file: common.env
    environment: [SHARED=list, FROM_HOST, MISSING, WHERE=docker]
    working_dir: sub
    stop_signal: SIGINT
    stop_grace_period: 2s
  b:
    command: [run, b]
    environment: {FLAG: true, PATH_ONLY: null}
    depends_on: [a]
    x-procmem:
      command: [run, b, --local]
      environment: {EXTRA: "1"}
""",
    )
    project = load_project(path, {"FROM_HOST": "host", "PATH_ONLY": "p", "PORT": "9000"})
    a, b = project.services["a"], project.services["b"]
    assert a.argv == ("/bin/echo", "hello", "big world")
    assert a.environment == {"FROM_FILE": "1", "SHARED": "list", "FROM_HOST": "host", "WHERE": "local"}
    assert a.working_dir == tmp_path / "sub"
    assert (a.stop_signal, a.stop_grace_s) == (signal.SIGINT, 2.0)
    assert b.argv == ("run", "b", "--local")
    assert b.environment == {"FLAG": "true", "PATH_ONLY": "p", "WHERE": "local", "EXTRA": "1"}
    assert b.depends_on == {"a": "service_started"}
    assert project.connect == ("tcp/127.0.0.1:9000",)


def test_start_order_and_selection(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        """
services:
  app: {command: x, depends_on: {db: {condition: service_healthy}, cache: {condition: service_started}}}
  cache: {command: x}
  db: {command: x, healthcheck: {test: [CMD, procmem, health, db]}, depends_on: [base]}
  base: {command: x}
  lonely: {command: x}
""",
    )
    project = load_project(path, {})
    assert project.order == ("base", "db", "cache", "app", "lonely")  # depth-first, deps in listed order
    assert project.selection(["db"]) == ["base", "db"]
    assert project.selection(None) == list(project.order)
    assert project.services["db"].healthcheck is not None
    assert project.services["db"].healthcheck.alive == "db"
    with pytest.raises(LaunchError, match="no such service: nope"):
        project.selection(["nope"])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "services:\n  a: {command: x, depends_on: [b]}\n  b: {command: x, depends_on: [a]}\n",
            "cycle: a -> b -> a",
        ),
        ("services:\n  a: {command: x, depends_on: [zzz]}\n", "undefined service zzz"),
        (
            "services:\n  a: {command: x, depends_on: {b: {condition: service_healthy}}}\n  b: {command: x}\n",
            "b has no healthcheck",
        ),
        ("services:\n  a: {image: only}\n", "no command"),
        ("services: [", "not valid YAML"),
        ("name: x\n", "has no services"),
        ("services: [a, b]\n", "has no services"),
        ("services:\n  a: just-a-string\n", "service a must be a mapping"),
        (
            "services:\n  a: {command: x, depends_on: {b: 3}}\n  b: {command: x}\n",
            "service a has a value of the wrong shape",
        ),
        ("services:\n  a: {command: x, healthcheck: [1, 2]}\n", "service a has a value of the wrong shape"),
        ("services:\n  a: {command: x, environment: 7}\n", "service a has a value of the wrong shape"),
        ("x-procmem: [1]\nservices:\n  a: {command: x}\n", "x-procmem must be a mapping"),
    ],
)
def test_bad_compose_files(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ComposeError, match=message) as raised:
        load_project(write(tmp_path, text), {})
    assert raised.value.exit_code == BAD_INPUT


SCALABLE = """
services:
  router: {command: x}
  recognition: {command: x, depends_on: [router]}
  segmentation:
    command: [procmem, run, segmentation]
    healthcheck: {test: [CMD, procmem, health, segmentation]}
    depends_on: {recognition: {condition: service_started}}
  capture: {command: x, depends_on: {segmentation: {condition: service_healthy}}}
"""


def test_scale_runs_replicas_each_with_its_share_and_token(tmp_path: Path) -> None:
    project = scaled(load_project(write(tmp_path, SCALABLE), {}), parse_scale(["segmentation=2"]))
    assert project.order == ("router", "recognition", "segmentation-1", "segmentation-2", "capture")
    assert project.groups == {"segmentation": ("segmentation-1", "segmentation-2")}
    for k in (1, 2):
        spec = project.services[f"segmentation-{k}"]
        assert spec.argv == ("procmem", "run", "segmentation")
        assert spec.environment["PROCMEM_REPLICA"] == f"{k}/2"
        assert spec.healthcheck is not None and spec.healthcheck.alive == f"segmentation-{k}"
    assert all(s.environment["PROCMEM_SEGMENTATION_REPLICAS"] == "2" for s in project.services.values())
    assert "PROCMEM_REPLICA" not in project.services["recognition"].environment
    assert project.services["capture"].depends_on == {
        "segmentation-1": "service_healthy",
        "segmentation-2": "service_healthy",
    }
    assert project.selection(["segmentation"]) == [
        "router",
        "recognition",
        "segmentation-1",
        "segmentation-2",
    ]


def test_deploy_replicas_in_the_file_and_scale_over_it(tmp_path: Path) -> None:
    text = SCALABLE.replace(
        "    command: [procmem, run, segmentation]",
        "    command: [procmem, run, segmentation]\n    deploy: {replicas: 3}",
    )
    project = load_project(write(tmp_path, text), {})
    assert [n for n in scaled(project).order if n.startswith("segmentation")] == [
        "segmentation-1",
        "segmentation-2",
        "segmentation-3",
    ]
    one = scaled(project, {"segmentation": 1})
    assert "segmentation" in one.services and one.groups == {}
    assert one.services["segmentation"].environment["PROCMEM_SEGMENTATION_REPLICAS"] == "1"


@pytest.mark.parametrize(
    ("scale", "message"),
    [
        (["recognition=2"], "recognition cannot run as 2 replicas"),
        (["nope=2"], "no such service nope"),
    ],
)
def test_only_segmentation_scales(tmp_path: Path, scale: list[str], message: str) -> None:
    with pytest.raises(ComposeError, match=message):
        scaled(load_project(write(tmp_path, SCALABLE), {}), parse_scale(scale))


@pytest.mark.parametrize("text", ["segmentation", "segmentation=0", "=2", "segmentation=two"])
def test_a_malformed_scale_is_a_config_error(text: str) -> None:
    with pytest.raises(ConfigError, match="--scale"):
        parse_scale([text])
