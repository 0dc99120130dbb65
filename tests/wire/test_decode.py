"""The compiled decode check (``codec._compiled``) accepts only what the reference check accepts
and builds the same message: every message type, and bodies with any field (nested ones too)
replaced by any msgpack value or removed. When it is unsure, decode falls back to the reference
check, so rejections keep their words (tests/wire/test_codec.py)."""

from __future__ import annotations

import copy
import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from procmem.wire import codec
from tests.examples import EXAMPLES

TYPES = sorted(EXAMPLES, key=repr)
EDGES: dict[type, list[Any]] = {
    float: [math.nan, math.inf, -math.inf, 0.0, -0.0, 1.0, -1.0, 1.01, 90.0, -90.0, -90.5, 1000.0, 0, 1],
    int: [-2, -1, 0, 1, 2, 3, 4096, 4097, 2**63, 1.0, True, None],
    str: ["", "x", "grasp", "idle", "ok", "no_plane", "rgb8", "start", "seed", "live", b"x", None],
    bytes: [b"", bytes(1), bytes(4), bytes(6), bytes(1023), bytes(1024), bytes(1025), "", None],
    dict: [{}, {"qos": 1}, {"qos": -1}, {"qos": 1.0}, {"qos": True}, {b"qos": 1}, {1: 1}, []],
    bool: [True, False, 0, 1, None],
}
"""Values for a field of each type: at the bounds the schemas state, just past them, and of other types."""
LIKE = {tp: st.sampled_from(values) for tp, values in EDGES.items()}
ANY = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**40), 2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.binary(max_size=8),
    st.lists(st.integers(-3, 50), max_size=5),
    st.lists(st.floats(-2, 2), max_size=5),
    st.dictionaries(st.text(max_size=3), st.integers(-2, 3), max_size=2),
)
"""Any msgpack value."""
Path = tuple[str | int, ...]


def paths(node: Any, at: Path = ()) -> list[Path]:
    """Every place in a decoded body: map entries and list items, nested ones included."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    return [p for key, value in items for p in ((*at, key), *paths(value, (*at, key)))]


def mutated(body: dict[str, Any], path: Path, value: Any, remove: bool) -> dict[str, Any]:
    out = copy.deepcopy(body)
    parent: Any = out
    for key in path[:-1]:
        parent = parent[key]
    if remove:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return out


def _at(body: dict[str, Any], path: Path) -> Any:
    node: Any = body
    for key in path:
        node = node[key]
    return node


def reference(cls: type[Any], body: dict[str, Any]) -> Any:
    return codec._checker(cls)(copy.deepcopy(body), cls.SCHEMA)


@pytest.mark.parametrize("cls", TYPES, ids=lambda c: c.SCHEMA)
def test_every_message_type_is_compiled_and_decodes_as_the_reference(cls: type[Any]) -> None:
    fast = codec._compiled(cls)
    assert fast is not None, f"{cls.SCHEMA} has no compiled check"
    body = codec.to_dict(EXAMPLES[cls])
    assert fast(copy.deepcopy(body)) == reference(cls, body) == EXAMPLES[cls]


def accepts_only_what_the_reference_accepts(cls: type[Any], changed: dict[str, Any]) -> None:
    fast = codec._compiled(cls)
    assert fast is not None
    try:
        got = fast(copy.deepcopy(changed))
    except Exception:
        return  # unsure: decode asks the reference check
    expected = reference(cls, changed)  # raises if the compiled check accepted what it refuses
    assert got == expected
    assert codec.encode(got) == codec.encode(expected)


@pytest.mark.parametrize("cls", TYPES, ids=lambda c: c.SCHEMA)
def test_every_edge_value_in_every_field(cls: type[Any]) -> None:
    """Each place of the example, every edge value of its type (and removed): a deterministic sweep."""
    body = codec.to_dict(EXAMPLES[cls])
    for path in paths(body):
        accepts_only_what_the_reference_accepts(cls, mutated(body, path, None, remove=True))
        for value in EDGES.get(type(_at(body, path)), [None]):
            accepts_only_what_the_reference_accepts(cls, mutated(body, path, value, remove=False))


@seed(20261217)
@settings(max_examples=800, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_the_compiled_check_accepts_only_what_the_reference_accepts(data: st.DataObject) -> None:
    cls = data.draw(st.sampled_from(TYPES))
    body = codec.to_dict(EXAMPLES[cls])
    path = data.draw(st.sampled_from(paths(body)))
    old = _at(body, path)
    like = LIKE.get(type(old))
    value = data.draw(st.one_of(like, like, like, ANY) if like is not None else ANY)
    accepts_only_what_the_reference_accepts(cls, mutated(body, path, value, data.draw(st.booleans())))
