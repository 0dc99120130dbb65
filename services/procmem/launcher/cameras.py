"""Several cameras through one deployment: one pipeline per camera, each in its own key
namespace, all sharing one router (``procmem up --cameras K``, ``--camera NS=SOURCE``).

A camera's pipeline is the compose file loaded again with that camera's variables:
``PROCMEM_NAMESPACE`` (its keys ``procmem/<ns>/...`` and liveliness tokens), ``PROCMEM_SOURCE``
(its capture) and ``PROCMEM_DB`` (its own memory database: one procedural memory per camera, as
each camera's keys are its own). Its processes are named ``<ns>/<service>``; the router is
started once, from the file as loaded without a camera. The cameras start stage by stage (every
camera's memory, then every camera's voting, ...), so their captures start together. Naming a
service selects it in every camera.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from procmem import settings
from procmem.errors import ConfigError
from procmem.launcher.model import Project, ServiceSpec, load_project, scaled, start_order

CAMERA_PREFIX = "cam"
"""``--cameras K`` names the cameras' namespaces cam1 .. camK."""
SHARED = ("run", "router")
"""A service whose command is ``procmem run router ...`` is shared by the cameras."""


@dataclass(frozen=True)
class Camera:
    """One camera: its pipeline's key namespace, and its capture source (None: ``$PROCMEM_SOURCE``)."""

    namespace: str
    source: str | None = None

    def environment(self, env: Mapping[str, str]) -> dict[str, str]:
        """``env`` with this camera's namespace, source and memory database (``<db>-<ns>``)."""
        db = Path(env.get(settings.DB_ENV) or settings.MEMORY_DB)
        out = {
            **env,
            settings.NAMESPACE_ENV: self.namespace,
            settings.DB_ENV: str(db.with_name(f"{db.stem}-{self.namespace}{db.suffix}")),
        }
        if self.source is not None:
            out[settings.SOURCE_ENV] = self.source
        return out


def parse_cameras(count: int | None, specs: Sequence[str]) -> list[Camera]:
    """``--cameras K`` or ``--camera NS=SOURCE`` flags -> the cameras; ConfigError for a bad one."""
    if count is not None and specs:
        raise ConfigError("--cameras", str(count), "give either --cameras K or --camera NS=SOURCE flags")
    if count is not None:
        if count < 1:
            raise ConfigError("--cameras", str(count), "must be >= 1")
        return [Camera(f"{CAMERA_PREFIX}{k}") for k in range(1, count + 1)]
    cameras = []
    for spec in specs:
        namespace, sep, source = spec.partition("=")
        if not sep or not source:
            raise ConfigError("--camera", spec, "use NS=SOURCE, e.g. left=realsense")
        cameras.append(Camera(settings.namespace(namespace), source))
    names = [c.namespace for c in cameras]
    if len(set(names)) != len(names):
        raise ConfigError("--camera", ",".join(names), "every camera needs a namespace of its own")
    return cameras


def camera_name(namespace: str, service: str) -> str:
    """The process name of ``service`` in camera ``namespace``."""
    return f"{namespace}/{service}"


def namespace_of(name: str) -> str | None:
    """The camera a process name belongs to: ``cam2/voting`` -> ``cam2``; None for a shared one."""
    namespace, sep, _ = name.partition("/")
    return namespace if sep else None


def deployment(
    path: str | Path,
    env: Mapping[str, str],
    scale: Mapping[str, int] | None = None,
    cameras: Sequence[Camera] = (),
) -> Project:
    """The compose file as ``procmem up`` runs it: scaled, and once per camera when there are any."""
    base = scaled(load_project(path, env), scale)
    if not cameras:
        return base
    shared = {name for name, spec in base.services.items() if _shared(spec)}
    services: dict[str, ServiceSpec] = {name: base.services[name] for name in base.order if name in shared}
    groups: dict[str, tuple[str, ...]] = {}
    per_camera: list[list[ServiceSpec]] = []
    for camera in cameras:
        part = scaled(load_project(path, camera.environment(env)), scale)
        rename = {n: n if n in shared else camera_name(camera.namespace, n) for n in part.services}
        per_camera.append(
            [
                dataclasses.replace(
                    part.services[name],
                    name=rename[name],
                    environment={**part.services[name].environment, settings.NAMESPACE_ENV: camera.namespace},
                    depends_on={rename[d]: c for d, c in part.services[name].depends_on.items()},
                )
                for name in part.order
                if name not in shared
            ]
        )
        singles = {n: (n,) for n in part.services if n not in shared}
        for group, members in {**singles, **part.groups}.items():
            groups[group] = (*groups.get(group, ()), *(rename[m] for m in members))
        for group, members in part.groups.items():
            groups[camera_name(camera.namespace, group)] = tuple(rename[m] for m in members)
    for specs in zip(*per_camera, strict=True):  # stage by stage: the cameras start together
        services.update((spec.name, spec) for spec in specs)
    return Project(base.path, services, base.connect, start_order(services), groups)


def _shared(spec: ServiceSpec) -> bool:
    return spec.argv[1:3] == SHARED
