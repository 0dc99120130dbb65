"""Other tools' formats: Foxglove's well-known schemas and ROS 2 messages, in files and live.

``images`` is the pure part (Frame <-> raw image buffers, no I/O). ``ros2`` holds the vendored
message definitions and the Frame <-> sensor_msgs mapping; ``rosbag2`` imports bags,
``ros2_export`` writes them; ``twins`` maps procmem messages to Foxglove messages, which
``foxglove_export`` writes to files and ``view`` serves live. The third-party packages come from
the optional extras and are imported through ``require``, so a missing one is one clear line.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from procmem.errors import ConfigError

EXTRAS = {"foxglove": "foxglove", "mcap_ros2": "ros2"}
"""Module -> the procmem extra that installs it."""


def require(module: str) -> ModuleType:
    """Import an optional dependency, or say which extra to install."""
    try:
        return importlib.import_module(module)
    except ImportError:
        extra = EXTRAS[module.split(".")[0]]
        raise ConfigError(
            "installation", module, f"this command needs the {extra} extra: pip install 'procmem[{extra}]'"
        ) from None
