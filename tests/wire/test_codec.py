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


# Issue 13, failures 2 and 5: values out of the schemas' bounds used to decode and kill a service
# (depth_scale 0, a negative size, a 7-byte patch) or join the memory's cue (unknown action, NaN).
OUT_OF_BOUNDS = [
    (messages.Frame, ("depth_scale",), 0.0, "out_of_range"),
    (messages.Frame, ("depth_scale",), -1000.0, "out_of_range"),
    (messages.Frame, ("width",), -2, "out_of_range"),
    (messages.Frame, ("height",), 0, "out_of_range"),
    (messages.Frame, ("fx",), float("nan"), "out_of_range"),
    (messages.Frame, ("cx",), float("inf"), "out_of_range"),
    (messages.Frame, ("gravity",), [0.0, 1.0], "out_of_range"),
    (messages.Frame, ("gravity",), [0.0, 2.0, 0.0], "invariant"),
    (messages.Frame, ("color",), b"\x01\x02\x03", "invariant"),
    (messages.Frame, ("depth",), b"", "invariant"),
    (messages.Hypotheses, ("objects", 0, "patch"), b"\x00" * 7, "out_of_range"),
    (messages.Hypotheses, ("hand", "patch"), b"\x00" * 1025, "out_of_range"),
    (messages.Hypotheses, ("objects", 1, "box"), [1, 2, -3, 4], "out_of_range"),
    (messages.Hypotheses, ("objects", 1, "angle"), 90.0, "out_of_range"),
    (messages.Hypotheses, ("plane",), [0.0, 1.0], "out_of_range"),
    (messages.Hypotheses, ("inlier_fraction",), float("nan"), "out_of_range"),
    (messages.Observation, ("target",), 1, "invariant"),
    (messages.Observation, ("action",), "juggle", "unknown_value"),
    (messages.Observation, ("objects", 0, "score"), float("-inf"), "out_of_range"),
    (messages.Execution, ("action",), "juggle", "unknown_value"),
    (messages.Execution, ("vote_share",), float("nan"), "out_of_range"),
    (messages.Execution, ("vote_share",), 1.5, "out_of_range"),
    (messages.Execution, ("first_seq",), 10, "invariant"),
    (messages.Execution, ("frames",), 0, "out_of_range"),
    (messages.TaskRecognition, ("cue", 0), ["bottle"], "out_of_range"),
    (messages.Ack, ("frame_seq",), -2, "out_of_range"),
]


@pytest.mark.parametrize(
    ("cls", "path", "value", "kind"),
    OUT_OF_BOUNDS,
    ids=[f"{c.__name__}.{'.'.join(map(str, p))}={v!r}" for c, p, v, _ in OUT_OF_BOUNDS],
)
def test_values_outside_the_schema_are_rejected(cls: type, path: tuple, value: object, kind: str) -> None:
    body = _body(EXAMPLES[cls])
    node = body
    for step in path[:-1]:
        node = node[step]
    node[path[-1]] = value
    with pytest.raises(SchemaError) as err:
        codec.decode(msgpack.packb(body, use_bin_type=True))
    assert err.value.kind == kind, err.value
    assert str(path[-1]) in str(err.value) or kind == "invariant"


def test_the_schema_files_say_the_bounds_json_schema_can() -> None:
    import json

    from tests.conftest import ROOT

    hyps = json.loads((ROOT / "schemas" / "Hypotheses.json").read_text())
    patch = hyps["$defs"]["Hypothesis"]["properties"]["patch"]
    assert patch["x-size"] == 1024 and patch["minLength"] == patch["maxLength"] == 1368  # base64 of 1024
    execution = json.loads((ROOT / "schemas" / "Execution.json").read_text())
    assert execution["properties"]["action"]["enum"] == list(messages.ACTIONS)
    frame = json.loads((ROOT / "schemas" / "Frame.json").read_text())
    assert "len(color) == width * height * 3" in frame["x-invariants"]
    assert frame["properties"]["gravity"]["anyOf"][0]["minItems"] == 3
