from __future__ import annotations

from typing import Any

import msgpack
import pytest

from procmem.errors import SchemaError
from procmem.wire import codec, messages
from tests.examples import EXAMPLES


def test_every_message_type_has_an_example() -> None:
    assert set(EXAMPLES) == set(messages.TOP_LEVEL)


@pytest.mark.parametrize("cls", messages.TOP_LEVEL, ids=lambda c: c.SCHEMA)
def test_round_trip_is_exact(cls: Any) -> None:
    msg = EXAMPLES[cls]
    payload, encoding = codec.encode(msg)
    assert encoding == f"application/msgpack;schema={cls.SCHEMA}/{cls.MAJOR}"
    assert codec.decode(payload, encoding) == msg
    assert codec.encode(codec.decode(payload))[0] == payload


def _body(msg: object) -> dict:
    return msgpack.unpackb(codec.encode(msg)[0])


def test_not_msgpack_is_rejected() -> None:
    with pytest.raises(SchemaError) as err:
        codec.decode(b"\xc1\xc1garbage")
    assert err.value.kind == "not_msgpack"


def test_missing_field_is_rejected() -> None:
    body = _body(EXAMPLES[messages.Execution])
    del body["object"]
    with pytest.raises(SchemaError, match="missing field.*object") as err:
        codec.decode(msgpack.packb(body))
    assert err.value.kind == "missing_field"


@pytest.mark.parametrize(
    ("field", "value"), [("frames", "9"), ("object", 3), ("vote_share", True), ("first_seq", 1.5)]
)
def test_wrong_type_is_rejected(field: str, value: object) -> None:
    body = _body(EXAMPLES[messages.Execution])
    body[field] = value
    with pytest.raises(SchemaError) as err:
        codec.decode(msgpack.packb(body))
    assert err.value.kind == "wrong_type"


def test_nested_wrong_type_names_the_path() -> None:
    body = _body(EXAMPLES[messages.Hypotheses])
    body["objects"][1]["patch"] = "text"
    with pytest.raises(SchemaError, match=r"objects\[1\]\.patch"):
        codec.decode(msgpack.packb(body, use_bin_type=True))


def test_unknown_major_version_is_rejected() -> None:
    body = _body(EXAMPLES[messages.Frame])
    body["schema"] = "Frame/3"
    with pytest.raises(SchemaError, match="major version") as err:
        codec.decode(msgpack.packb(body, use_bin_type=True))
    assert err.value.kind == "version"


def test_a_frame_of_major_1_decodes_with_gravity_unknown() -> None:
    body = _body(EXAMPLES[messages.Frame])
    del body["gravity"]
    body["schema"] = "Frame/1"
    old = msgpack.packb(body, use_bin_type=True)
    frame = codec.decode(old, "application/msgpack;schema=Frame/1")
    assert frame.gravity is None and frame.color == EXAMPLES[messages.Frame].color
    with pytest.raises(SchemaError) as err:  # the payload's version and the channel's must agree
        codec.decode(old, "application/msgpack;schema=Frame/2")
    assert err.value.kind == "encoding"


def test_a_task_recognition_of_major_1_decodes_with_known_unassessed() -> None:
    body = _body(EXAMPLES[messages.TaskRecognition])
    del body["known"]
    body["schema"] = "TaskRecognition/1"
    rec = codec.decode(msgpack.packb(body, use_bin_type=True), "application/msgpack;schema=TaskRecognition/1")
    assert rec.known is None and rec.name == EXAMPLES[messages.TaskRecognition].name
    body["schema"] = "TaskRecognition/2"
    with pytest.raises(SchemaError, match="known") as err:
        codec.decode(msgpack.packb(body, use_bin_type=True))
    assert err.value.kind == "missing_field"


def test_the_wire_recall_modes_are_the_memory_s() -> None:
    from typing import get_args

    from procmem.core.emart import MODES

    assert get_args(messages.RecallMode) == MODES


def test_a_frame_of_major_2_needs_its_gravity_field() -> None:
    body = _body(EXAMPLES[messages.Frame])
    del body["gravity"]
    with pytest.raises(SchemaError, match="gravity") as err:
        codec.decode(msgpack.packb(body, use_bin_type=True))
    assert err.value.kind == "missing_field"


def test_encoding_must_match_payload() -> None:
    payload, _ = codec.encode(EXAMPLES[messages.Execution])
    with pytest.raises(SchemaError) as err:
        codec.decode(payload, "application/msgpack;schema=Frame/1")
    assert err.value.kind == "encoding"


def test_literal_fields_are_checked() -> None:
    body = _body(EXAMPLES[messages.DemoControl])
    body["command"] = "pause"
    with pytest.raises(SchemaError, match="pause"):
        codec.decode(msgpack.packb(body))
