"""The schemas/ folder is exactly what the dataclasses generate, and every example validates."""

from __future__ import annotations

import base64
import json
from typing import Any

import msgpack
import pytest
from jsonschema import Draft202012Validator

from procmem.wire import codec, messages, schema
from tests.conftest import ROOT
from tests.examples import EXAMPLES


def as_json(value: object) -> object:
    """msgpack -> JSON mapping: bin becomes base64 text, as the schemas declare."""
    if isinstance(value, bytes):
        return base64.b64encode(value).decode()
    if isinstance(value, dict):
        return {k: as_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [as_json(v) for v in value]
    return value


def test_schema_files_are_generated_from_code() -> None:
    files = {p.stem for p in (ROOT / "schemas").glob("*.json")}
    assert files == {cls.SCHEMA for cls in messages.TOP_LEVEL}
    for cls in messages.TOP_LEVEL:
        assert (ROOT / "schemas" / f"{cls.SCHEMA}.json").read_text() == schema.schema_text(cls), cls.SCHEMA


@pytest.mark.parametrize("cls", messages.TOP_LEVEL, ids=lambda c: c.SCHEMA)
def test_examples_validate_against_their_schema(cls: Any) -> None:
    doc = json.loads((ROOT / "schemas" / f"{cls.SCHEMA}.json").read_text())
    Draft202012Validator.check_schema(doc)
    body = msgpack.unpackb(codec.encode(EXAMPLES[cls])[0])
    Draft202012Validator(doc).validate(as_json(body))


def test_schema_rejects_an_extra_field() -> None:
    doc = schema.schema_of(messages.Ack)
    body = as_json(msgpack.unpackb(codec.encode(EXAMPLES[messages.Ack])[0]))
    body["surprise"] = 1  # type: ignore[index]
    assert not Draft202012Validator(doc).is_valid(body)
