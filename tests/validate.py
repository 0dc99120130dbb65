"""Check messages against the committed JSON Schema files (used by every service test)."""

from __future__ import annotations

import functools
import json
from typing import Any

import msgpack
from jsonschema import Draft202012Validator

from procmem.wire import codec
from tests.conftest import ROOT
from tests.wire.test_schema import as_json


@functools.cache
def _validator(name: str) -> Draft202012Validator:
    return Draft202012Validator(json.loads((ROOT / "schemas" / f"{name}.json").read_text()))


def validate_payload(payload: bytes) -> None:
    """Validate raw bus bytes against the schema they name (raises jsonschema.ValidationError)."""
    body = msgpack.unpackb(payload, raw=False)
    _validator(body["schema"].split("/")[0]).validate(as_json(body))


def validate_message(msg: Any) -> None:
    """Validate a message object as it would be published."""
    validate_payload(codec.encode(msg)[0])
