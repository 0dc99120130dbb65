"""The Zenoh shell: ``Bus`` (one session: publishers, subscribers, queries, liveliness) and
``serve``/``run_service`` (how every service process runs on it). Settings come from
``procmem.settings``; ``BusConfig`` and the bus flags are re-exported here for convenience.
"""

from procmem.bus.serve import Progress, Rejections, run_service, serve, stop_on_signals, wait_for
from procmem.bus.session import Bus, Inbox, open_session, zenoh_config
from procmem.settings import DEFAULT_ENDPOINT, BusConfig, add_bus_args, bus_config_from_args

__all__ = [
    "DEFAULT_ENDPOINT",
    "Bus",
    "BusConfig",
    "Inbox",
    "Progress",
    "Rejections",
    "add_bus_args",
    "bus_config_from_args",
    "open_session",
    "run_service",
    "serve",
    "stop_on_signals",
    "wait_for",
    "zenoh_config",
]
