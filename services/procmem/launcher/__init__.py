"""Launch compose.yaml's services as local processes (``procmem up``), without Docker.

``model`` reads the compose file (interpolation, ``x-procmem`` overrides, start order),
``process`` supervises one process, ``health`` watches liveliness tokens, and ``launcher``
ties them together. Only PyYAML is needed to read the file; zenoh is imported when the
launcher first checks health.
"""

from procmem.launcher.cameras import Camera, deployment, parse_cameras
from procmem.launcher.launcher import Launcher
from procmem.launcher.model import (
    LaunchError,
    Project,
    ServiceSpec,
    interpolate,
    load_project,
    parse_scale,
    scaled,
)
from procmem.launcher.process import ProcessStatus

__all__ = [
    "Camera",
    "LaunchError",
    "Launcher",
    "ProcessStatus",
    "Project",
    "ServiceSpec",
    "deployment",
    "interpolate",
    "load_project",
    "parse_cameras",
    "parse_scale",
    "scaled",
]
