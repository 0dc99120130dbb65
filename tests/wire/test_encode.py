"""The compiled encoder gives the bytes of the plain recursive mapping, for every message type."""

from __future__ import annotations

import dataclasses
from typing import Any

import msgpack
import pytest

from procmem.wire import codec, messages
from tests.examples import EXAMPLES, hypothesis


def reference(msg: Any) -> bytes:
    """Every nested message a map, every sequence a list, fields in order, then the schema."""
    body = {**dataclasses.asdict(msg), "schema": f"{type(msg).SCHEMA}/{type(msg).MAJOR}"}
    return msgpack.packb(body, use_bin_type=True)


@pytest.mark.parametrize("cls", sorted(EXAMPLES, key=repr))
def test_every_message_encodes_to_the_reference_bytes(cls: type[Any]) -> None:
    msg = EXAMPLES[cls]
    assert codec.encode(msg)[0] == reference(msg)
    assert codec.decode(*codec.encode(msg)) == msg


def test_nested_and_optional_messages_and_tuples_become_maps_and_lists() -> None:
    hyps = dataclasses.replace(
        EXAMPLES[messages.Hypotheses], objects=[hypothesis(1), hypothesis(2)], hand=None
    )
    body = codec.to_dict(hyps)
    assert [o["box"] for o in body["objects"]] == [[1, 20, 30, 40], [2, 20, 30, 40]]
    assert body["hand"] is None
    boxed = dataclasses.replace(hypothesis(1), box=(1, 20, 30, 40))  # type: ignore[arg-type]
    as_tuple = dataclasses.replace(hyps, objects=[boxed])
    assert codec.to_dict(as_tuple)["objects"][0]["box"] == [1, 20, 30, 40]
    assert list(body) == [f.name for f in dataclasses.fields(messages.Hypotheses)]
