"""One module per process (router, capture, segmentation, recognition, voting, memory).

Each is a thin ``Service`` (``service.py``) named ``SERVICE`` in its module: it subscribes, adapts
messages to core types, calls the core and publishes. ``procmem run <process>`` runs any of them
the same way (``procmem.bus.run_service``); ``pipeline.InProcessPipeline`` wires the same objects
in one process.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from procmem.services.service import Service

PROCESSES = ("router", "capture", "segmentation", "recognition", "voting", "memory")
"""What ``procmem run`` starts: the router, then the pipeline, upstream first."""


def service_class(process: str) -> type[Service]:
    """The Service class of ``procmem run <process>``."""
    cls: type[Service] = importlib.import_module(f"procmem.services.{process}").SERVICE
    return cls
