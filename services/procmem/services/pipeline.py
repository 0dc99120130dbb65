"""The pipeline in one process: the same Service objects the processes run, wired by their keys.

Used as the baseline of the benchmarks and as the reference the bus must agree with in the
end-to-end tests: feeding a recording through ``InProcessPipeline`` gives exactly the messages the
five processes publish for it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from procmem.services.service import Service


def key_matches(expr: str, key: str) -> bool:
    """Whether a relative key expression (``a/b``, ``a/*``, ``a/**``) matches a relative key."""
    if expr.endswith("/**"):
        prefix = expr[:-3]
        return key == prefix or key.startswith(prefix + "/")
    if expr.endswith("/*"):
        prefix = expr[:-2]
        return key.startswith(prefix + "/") and "/" not in key[len(prefix) + 1 :]
    return expr == key


@dataclass(frozen=True, slots=True)
class Published:
    """One message a service published: its relative key and the message."""

    key: str
    msg: Any


class InProcessPipeline:
    """Routes each service's outputs to the services that subscribe to them, depth first, in order."""

    def __init__(self, services: Iterable[Service]) -> None:
        self.services = list(services)

    def feed(self, key: str, msg: Any) -> list[Published]:
        """Deliver ``msg`` on ``key``; returns everything published as a consequence, in order."""
        out: list[Published] = []
        pending: deque[tuple[str, Any]] = deque([(key, msg)])
        while pending:
            k, m = pending.popleft()
            for service in self.services:
                if any(key_matches(expr, k) for expr in service.inputs):
                    for topic, produced in service.handle(k, m):
                        out.append(Published(topic.suffix, produced))
                        pending.append((topic.suffix, produced))
        return out

    def run(self, messages: Iterable[tuple[str, Any]]) -> Iterator[Published]:
        """Feed a stream of (relative key, message) and yield every published message."""
        for key, msg in messages:
            yield from self.feed(key, msg)

    def close(self) -> None:
        for service in self.services:
            service.close()
