"""One exception tree: callers catch ``ProcmemError``; tests assert the specific class."""

from __future__ import annotations


class ProcmemError(Exception):
    """Base of every error procmem raises on purpose (bad input, config, files, transport)."""


class ConfigError(ProcmemError, ValueError):
    """A setting, flag or config file value is invalid."""

    def __init__(self, key: str, value: object, reason: str) -> None:
        super().__init__(f"invalid {key} {value!r}: {reason}")
        self.key, self.value, self.reason = key, value, reason


class SchemaError(ProcmemError, ValueError):
    """A payload does not match its message schema (not msgpack, missing field, wrong type, version)."""

    def __init__(self, schema: str, reason: str, kind: str = "invalid") -> None:
        super().__init__(f"{schema}: {reason}")
        self.schema, self.reason, self.kind = schema, reason, kind


class TransportError(ProcmemError):
    """The Zenoh session could not be opened, or a port or endpoint is unusable."""


class RecordingError(ProcmemError):
    """An MCAP recording is missing, corrupt, truncated or not a procmem recording."""


class ModelError(ProcmemError):
    """A model file is missing, corrupt or of another feature version."""


class StoreError(ProcmemError):
    """The procedural-memory database is corrupt, newer than this code, or unwritable."""
