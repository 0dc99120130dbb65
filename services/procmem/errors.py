"""One exception tree: callers catch ``ProcmemError``; tests assert the specific class.

Each class carries the exit status a command ends with (README, "Exit status"): 2 when the command
line or what it points at is wrong, so running it again unchanged fails the same way (a bad flag
or setting, a missing or damaged config file, model, database or recording); 1 when something
failed at run time (the bus, a process it started). ``procmem up`` restarts a service only on 1.
"""

from __future__ import annotations

from typing import ClassVar

RUNTIME_FAILURE = 1
BAD_INPUT = 2


class ProcmemError(Exception):
    """Base of every error procmem raises on purpose (bad input, config, files, transport)."""

    exit_code: ClassVar[int] = RUNTIME_FAILURE


class ConfigError(ProcmemError, ValueError):
    """A setting, flag or config file value is invalid."""

    exit_code = BAD_INPUT

    def __init__(self, key: str, value: object, reason: str) -> None:
        super().__init__(f"invalid {key} {value!r}: {reason}")
        self.key, self.value, self.reason = key, value, reason


class SchemaError(ProcmemError, ValueError):
    """A payload does not match its message schema (not msgpack, missing field, wrong type, version)."""

    exit_code = BAD_INPUT

    def __init__(self, schema: str, reason: str, kind: str = "invalid") -> None:
        super().__init__(f"{schema}: {reason}")
        self.schema, self.reason, self.kind = schema, reason, kind


class InputError(ProcmemError):
    """A file or folder a command was given is missing, unreadable or not what the command reads."""

    exit_code = BAD_INPUT


class TransportError(ProcmemError):
    """The Zenoh session could not be opened, or a port or endpoint is unusable."""


class LossError(ProcmemError):
    """A lossless run lost messages: a service dropped or rejected some (its acks say which)."""


class RecordingError(ProcmemError):
    """An MCAP recording is missing, corrupt, truncated or not a procmem recording."""

    exit_code = BAD_INPUT


class ModelError(ProcmemError):
    """A model file is missing, corrupt or of another feature version."""

    exit_code = BAD_INPUT


class StoreError(ProcmemError):
    """The procedural-memory database is corrupt, newer than this code, or unwritable."""

    exit_code = BAD_INPUT
