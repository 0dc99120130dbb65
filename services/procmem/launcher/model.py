"""compose.yaml as data: interpolation, the ``x-procmem`` local overrides, and start order.

Only what a local process runner needs is modelled (command, environment, dependencies,
healthcheck, restart, stop); image, build, ports and volumes belong to Docker and are ignored.
Local differences live in ``x-procmem`` blocks, so one file serves both Docker and ``procmem up``:

* top level ``x-procmem.environment`` is added to every service's environment, and
  ``x-procmem.connect`` is the endpoint the launcher watches liveliness tokens on;
* a service's ``x-procmem`` block replaces that service's keys (``environment`` is merged).
"""

from __future__ import annotations

import dataclasses
import re
import shlex
import signal
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from procmem import settings
from procmem.errors import BAD_INPUT, ConfigError, ProcmemError
from procmem.wire import keys

EXTENSION = "x-procmem"
CONDITIONS = ("service_started", "service_healthy", "service_completed_successfully")

_VAR = re.compile(
    r"\$(?:(?P<escaped>\$)"
    r"|\{(?P<braced>[A-Za-z_][A-Za-z0-9_]*)(?:(?P<op>:?[-?+])(?P<arg>(?:[^{}]|\{[^{}]*\})*))?\}"
    r"|(?P<named>[A-Za-z_][A-Za-z0-9_]*))"
)
_DURATION = re.compile(r"(\d+(?:\.\d+)?)(us|ms|s|m|h)")
_UNIT_S = {"us": 1e-6, "ms": 1e-3, "s": 1.0, "m": 60.0, "h": 3600.0}


class LaunchError(ProcmemError):
    """A compose file cannot be run, or a service did not start or become healthy."""


class ComposeError(LaunchError):
    """The compose file itself is wrong (unreadable, not YAML, a value of the wrong shape)."""

    exit_code = BAD_INPUT


def interpolate(text: str, env: Mapping[str, str]) -> str:
    """Compose interpolation: ``$VAR``, ``${VAR}``, ``${VAR:-default}``, ``${VAR-default}``,
    ``${VAR:?error}``, ``${VAR?error}``, ``${VAR:+alt}``, ``${VAR+alt}`` and ``$$`` for a literal $."""

    def sub(m: re.Match[str]) -> str:
        if m["escaped"]:
            return "$"
        name = m["braced"] or m["named"]
        value, op, arg = env.get(name), m["op"], m["arg"] or ""
        unset = value is None or (op is not None and op.startswith(":") and value == "")
        if op is None:
            return value or ""
        if op.endswith("-"):
            return interpolate(arg, env) if unset else str(value)
        if op.endswith("?"):
            if unset:
                raise ComposeError(f"required variable {name} is missing a value: {interpolate(arg, env)}")
            return str(value)
        return "" if unset else interpolate(arg, env)

    return _VAR.sub(sub, text)


def _interpolate_tree(node: Any, env: Mapping[str, str]) -> Any:
    if isinstance(node, str):
        return interpolate(node, env)
    if isinstance(node, list):
        return [_interpolate_tree(v, env) for v in node]
    if isinstance(node, dict):
        return {k: _interpolate_tree(v, env) for k, v in node.items()}
    return node


def duration_s(value: str | float | int | None, default_s: float) -> float:
    """A compose duration (``1m30s``, ``500ms``, ``10s`` or a number of seconds) in seconds."""
    if value is None:
        return default_s
    if isinstance(value, int | float):
        return float(value)
    parts = _DURATION.findall(value)
    if not parts or "".join(n + u for n, u in parts) != value.replace(" ", ""):
        raise ConfigError("duration", value, "use e.g. 500ms, 10s or 1m30s")
    return sum(float(n) * _UNIT_S[u] for n, u in parts)


def _argv(value: str | list[str] | None) -> list[str]:
    """``command``/``entrypoint``: a list is exec'd as is, a string is split like a shell would."""
    if value is None:
        return []
    return shlex.split(value) if isinstance(value, str) else [str(v) for v in value]


def _env_map(value: list[str] | dict[str, Any] | None, host: Mapping[str, str]) -> dict[str, str]:
    """``environment`` as a list (``K=V`` or ``K``) or a map; a bare/empty key takes the host's value."""
    if value is None:
        return {}
    pairs = (
        [(k, v) for k, v in value.items()]
        if isinstance(value, dict)
        else [tuple(item.split("=", 1)) if "=" in item else (item, None) for item in value]
    )
    out: dict[str, str] = {}
    for k, v in pairs:
        if v is None:
            if k in host:
                out[k] = host[k]
        else:
            out[k] = str(v).lower() if isinstance(v, bool) else str(v)
    return out


def _env_files(value: Any, base: Path) -> dict[str, str]:
    """``env_file``: KEY=VALUE lines (``#`` comments); entries may be ``{path, required}``."""
    entries = [value] if isinstance(value, str | dict) else list(value or [])
    out: dict[str, str] = {}
    for entry in entries:
        path, required = (
            (entry["path"], entry.get("required", True)) if isinstance(entry, dict) else (entry, True)
        )
        file = base / path
        if not file.exists():
            if required:
                raise ComposeError(f"env_file {file} does not exist")
            continue
        for line in file.read_text().splitlines():
            line = line.strip()
            if line and not line.startswith("#") and "=" in line:
                k, v = line.split("=", 1)
                out[k.strip()] = v.strip().strip("'\"")
    return out


@dataclass(frozen=True)
class Healthcheck:
    """``procmem health NAME`` checks become a liveliness-token lookup; other tests are run as commands."""

    alive: str | None
    """The service whose token ``procmem/<namespace>/alive/<alive>`` means healthy."""
    namespace: str
    argv: tuple[str, ...]
    """Any other test, exec'd until it exits 0 (``CMD-SHELL`` runs through ``/bin/sh -c``)."""
    interval_s: float
    timeout_s: float

    @classmethod
    def parse(cls, spec: dict[str, Any] | None, env: Mapping[str, str]) -> Healthcheck | None:
        if not spec or spec.get("disable") in (True, "true"):
            return None
        test = spec.get("test")
        argv = ["CMD-SHELL", test] if isinstance(test, str) else [str(t) for t in test or []]
        if not argv or argv[0] == "NONE":
            return None
        argv = ["/bin/sh", "-c", " ".join(argv[1:])] if argv[0] == "CMD-SHELL" else argv[1:]
        words = argv[2].split() if argv[:2] == ["/bin/sh", "-c"] else argv
        alive = words[2] if len(words) >= 3 and words[:2] == ["procmem", "health"] else None
        return cls(
            alive=alive,
            namespace=settings.namespace(None, env),
            argv=tuple(argv),
            interval_s=duration_s(spec.get("start_interval"), 0.5),
            timeout_s=duration_s(spec.get("timeout"), 30.0),
        )


@dataclass(frozen=True)
class Restart:
    """``restart``: ``no``, ``always``, ``unless-stopped`` (same as always here) or ``on-failure[:N]``."""

    policy: str = "no"
    max_retries: int | None = None

    @classmethod
    def parse(cls, value: str | None) -> Restart:
        text = str(value or "no")
        policy, _, count = text.partition(":")
        if policy not in ("no", "always", "unless-stopped", "on-failure") or (count and not count.isdigit()):
            raise ConfigError("restart", text, "use no, always, unless-stopped or on-failure[:N]")
        return cls(policy, int(count) if count else None)

    def wants(self, exit_code: int, restarts: int) -> bool:
        """Whether a process that exited with ``exit_code`` after ``restarts`` restarts runs again.

        Never after ``BAD_INPUT`` (exit status 2: a bad flag, setting, model or database), which
        would fail the same way again; unlike Docker, which restarts on any failure.
        """
        if self.policy == "no" or (self.max_retries is not None and restarts >= self.max_retries):
            return False
        if exit_code == BAD_INPUT:
            return False
        return self.policy != "on-failure" or exit_code != 0


@dataclass(frozen=True)
class ServiceSpec:
    """One compose service, resolved for a local run."""

    name: str
    argv: tuple[str, ...]
    environment: dict[str, str]
    working_dir: Path
    depends_on: dict[str, str]
    """Dependency name -> condition."""
    healthcheck: Healthcheck | None
    restart: Restart
    stop_signal: signal.Signals
    stop_grace_s: float
    replicas: int = 1
    """``deploy.replicas`` (or ``scale``): how many processes run this service."""


@dataclass(frozen=True)
class Project:
    """A compose file's services in start order, plus where the launcher watches health."""

    path: Path
    services: dict[str, ServiceSpec]
    connect: tuple[str, ...]
    order: tuple[str, ...] = field(default=())
    groups: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """A name that stands for several processes -> them: a scaled service's replicas, a service
    of every camera (launcher/cameras.py)."""

    def selection(self, names: list[str] | None) -> list[str]:
        """``names`` plus everything they depend on, in start order (all services when None)."""
        if not names:
            return list(self.order)
        names = [r for n in names for r in self.groups.get(n, (n,))]
        unknown = sorted(set(names) - set(self.services))
        if unknown:
            raise ComposeError(f"no such service: {', '.join(unknown)} (have {', '.join(self.order)})")
        wanted: set[str] = set()
        todo = list(names)
        while todo:
            name = todo.pop()
            if name not in wanted:
                wanted.add(name)
                todo.extend(self.services[name].depends_on)
        return [n for n in self.order if n in wanted]


def parse_scale(texts: list[str]) -> dict[str, int]:
    """``--scale NAME=N`` flags -> {NAME: N}; ConfigError for a malformed one."""
    out = {}
    for text in texts:
        name, sep, count = text.partition("=")
        if not sep or not name or not count.isdigit() or int(count) < 1:
            raise ConfigError("--scale", text, "use SERVICE=N with N >= 1, e.g. segmentation=2")
        out[name] = int(count)
    return out


def scaled(project: Project, scale: Mapping[str, int] | None = None) -> Project:
    """``project`` (as loaded) with its services run as replica processes: as many as ``scale``
    says, else the compose file's ``deploy.replicas``.

    Replica K of N of ``segmentation`` is the process ``segmentation-K`` with ``$PROCMEM_REPLICA``
    K/N, healthy when its own token (``alive/segmentation-K``) is held; every process gets
    ``$PROCMEM_SEGMENTATION_REPLICAS`` N (recognition restores frame order from it), and whatever
    depended on the service depends on each of its replicas.
    """
    counts = {name: spec.replicas for name, spec in project.services.items()}
    for name, n in (scale or {}).items():
        if name not in project.services:
            raise ComposeError(f"--scale: no such service {name} (have {', '.join(project.order)})")
        counts[name] = n
    for name, n in counts.items():
        if n != 1 and name not in keys.SCALABLE:
            raise ComposeError(f"{name} cannot run as {n} replicas: only {', '.join(keys.SCALABLE)} can")
    names = {
        name: tuple(keys.replica_name(name, k) for k in range(1, n + 1)) if n > 1 else (name,)
        for name, n in counts.items()
    }
    shared = {settings.replicas_env(name): str(n) for name, n in counts.items() if name in keys.SCALABLE}
    services: dict[str, ServiceSpec] = {}
    for name, spec in project.services.items():
        depends = {r: condition for dep, condition in spec.depends_on.items() for r in names[dep]}
        instances = names[name]
        for k, instance in enumerate(instances, start=1):
            env, health = {**spec.environment, **shared}, spec.healthcheck
            if len(instances) > 1:
                env[settings.REPLICA_ENV] = f"{k}/{len(instances)}"
                if health is not None and health.alive == name:
                    health = dataclasses.replace(health, alive=instance)
            services[instance] = dataclasses.replace(
                spec, name=instance, environment=env, depends_on=depends, healthcheck=health
            )
    replicas = {name: r for name, r in names.items() if len(r) > 1}
    return Project(project.path, services, project.connect, start_order(services), replicas)


def start_order(services: dict[str, ServiceSpec]) -> tuple[str, ...]:
    """Dependencies first; ties keep file order. A cycle or an unknown dependency is an error."""
    order: list[str] = []
    state: dict[str, str] = {}

    def visit(name: str, path: tuple[str, ...]) -> None:
        if state.get(name) == "done":
            return
        if state.get(name) == "visiting":
            raise ComposeError(f"dependency cycle: {' -> '.join((*path, name))}")
        state[name] = "visiting"
        for dep in services[name].depends_on:
            if dep not in services:
                raise ComposeError(f"service {name} depends on undefined service {dep}")
            visit(dep, (*path, name))
        state[name] = "done"
        order.append(name)

    for name in services:
        visit(name, ())
    return tuple(order)


def _depends_on(value: list[str] | dict[str, Any] | None, name: str) -> dict[str, str]:
    if isinstance(value, list):
        return dict.fromkeys(value, "service_started")
    out = {}
    for dep, spec in (value or {}).items():
        condition = spec.get("condition", "service_started")
        if condition not in CONDITIONS:
            raise ConfigError(f"{name}.depends_on.{dep}.condition", condition, f"use one of {CONDITIONS}")
        out[dep] = condition
    return out


def _service(
    name: str, raw: dict[str, Any], local_env: dict[str, str], base: Path, host: Mapping[str, str]
) -> ServiceSpec:
    override = raw.get(EXTENSION) or {}
    merged = {**raw, **{k: v for k, v in override.items() if k != "environment"}}
    env = {
        **_env_files(merged.get("env_file"), base),
        **_env_map(merged.get("environment"), host),
        **local_env,
        **_env_map(override.get("environment"), host),
    }
    argv = _argv(merged.get("entrypoint")) + _argv(merged.get("command"))
    if not argv:
        raise ComposeError(f"service {name} has no command (procmem up cannot run an image's default)")
    stop_name = str(merged.get("stop_signal", "SIGTERM")).upper()
    try:
        stop_signal = signal.Signals[stop_name if stop_name.startswith("SIG") else f"SIG{stop_name}"]
    except KeyError:
        raise ConfigError(f"{name}.stop_signal", stop_name, "not a signal name") from None
    return ServiceSpec(
        name=name,
        argv=tuple(argv),
        environment=env,
        working_dir=(base / merged["working_dir"]) if merged.get("working_dir") else base,
        depends_on=_depends_on(merged.get("depends_on"), name),
        healthcheck=Healthcheck.parse(merged.get("healthcheck"), {**host, **env}),
        restart=Restart.parse(merged.get("restart")),
        stop_signal=stop_signal,
        stop_grace_s=duration_s(merged.get("stop_grace_period"), 10.0),
        replicas=_replicas(name, merged),
    )


def _replicas(name: str, merged: dict[str, Any]) -> int:
    """``deploy.replicas``, else ``scale``, else 1."""
    value = (merged.get("deploy") or {}).get("replicas", merged.get("scale", 1))
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"{name}.deploy.replicas", value, "must be a whole number >= 1")
    return value


def _checked_service(
    path: Path, name: str, spec: Any, local_env: dict[str, str], host: Mapping[str, str]
) -> ServiceSpec:
    """``_service``, with a value of the wrong shape anywhere in it reported as one line."""
    if not isinstance(spec, dict | None):
        raise ComposeError(f"{path}: service {name} must be a mapping, not {type(spec).__name__}")
    try:
        return _service(name, spec or {}, local_env, path.parent, host)
    except (AttributeError, TypeError, ValueError, KeyError) as exc:
        if isinstance(exc, ProcmemError):
            raise
        raise ComposeError(f"{path}: service {name} has a value of the wrong shape ({exc})") from None


def load_project(path: str | Path, env: Mapping[str, str] | None = None) -> Project:
    """Read, interpolate (with ``env``, default this process's environment) and resolve a compose file."""
    path = Path(path).resolve()
    host = settings.environment() if env is None else dict(env)
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ComposeError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ComposeError(f"{path} is not a text file") from None
    except yaml.YAMLError as exc:
        raise ComposeError(f"{path} is not valid YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("services"), dict):
        raise ComposeError(f"{path} has no services")
    doc = _interpolate_tree(raw, host)
    local = doc.get(EXTENSION) or {}
    if not isinstance(local, dict):
        raise ComposeError(f"{path}: {EXTENSION} must be a mapping")
    local_env = _env_map(local.get("environment"), host)
    services = {
        name: _checked_service(path, name, spec, local_env, host) for name, spec in doc["services"].items()
    }
    for spec in services.values():
        for dep, condition in spec.depends_on.items():
            if condition == "service_healthy" and dep in services and services[dep].healthcheck is None:
                raise ComposeError(
                    f"service {spec.name} waits for {dep} to be healthy, but {dep} has no healthcheck"
                )
    connect = local.get("connect")
    if isinstance(connect, list):
        endpoints = tuple(str(e) for e in connect)
    else:
        endpoints = settings.connect(str(connect).split(",") if connect else None, host)
    return Project(path, services, endpoints, start_order(services))
