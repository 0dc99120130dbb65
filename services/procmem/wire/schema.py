"""JSON Schemas of the messages, generated from the dataclasses so that the two always agree.

The files in the top-level ``schemas/`` folder are this module's output (``procmem schemas
--write schemas``); a test regenerates them and compares. msgpack ``bin`` fields appear as strings
with ``contentEncoding: base64``, the usual JSON mapping of binary data, and ``x-msgpack: bin``.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from typing import Any, Literal

from procmem.wire import messages

DIALECT = "https://json-schema.org/draft/2020-12/schema"


def schema_of(cls: type) -> dict[str, Any]:
    """The JSON Schema document of a top-level message type."""
    defs: dict[str, Any] = {}
    body = _object(cls, defs)
    name, major = cls.SCHEMA, cls.MAJOR  # type: ignore[attr-defined]
    body["properties"] = {
        "schema": {"const": f"{name}/{major}", "description": "message type and major version"},
        **body["properties"],
    }
    body["required"] = ["schema", *body["required"]]
    doc: dict[str, Any] = {
        "$schema": DIALECT,
        "$id": f"https://procmem.dev/schemas/{name}/{major}",
        "title": name,
        "x-major": major,
        "x-encoding": f"application/msgpack;schema={name}/{major}",
        **body,
    }
    if defs:
        doc["$defs"] = defs
    return doc


def schema_text(cls: type) -> str:
    """The schema as the canonical JSON text written to ``schemas/`` and embedded in MCAP."""
    return json.dumps(schema_of(cls), indent=2, sort_keys=False) + "\n"


def _object(cls: type, defs: dict[str, Any]) -> dict[str, Any]:
    hints = typing.get_type_hints(cls)
    props: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        meta = dict(f.metadata)
        prop = _type(hints[f.name], defs)
        prop["description"] = meta.pop("doc", "")
        _constrain(prop, meta)
        props[f.name] = prop
    out = {
        "description": (cls.__doc__ or "").strip().splitlines()[0],
        "type": "object",
        "properties": props,
        "required": [f.name for f in dataclasses.fields(cls)],
        "additionalProperties": False,
    }
    invariants = getattr(cls, "INVARIANTS", ())
    if invariants:
        out["x-invariants"] = [rule for rule, _ in invariants]
    return out


def _constrain(prop: dict[str, Any], constraints: dict[str, Any]) -> None:
    """Put a field's constraints on its schema: on the value, not on the null of a nullable field;
    ``items`` merged into the item schema; a bytes length also as its base64 text length."""
    target = prop["anyOf"][0] if "anyOf" in prop else prop
    for nested in ("items", "additionalProperties"):
        inner = constraints.pop(nested, None)
        if inner is not None:
            _constrain(target[nested], dict(inner))
    if "x-size" in constraints:
        target["minLength"] = target["maxLength"] = 4 * -(-constraints["x-size"] // 3)
    target.update(constraints)


def _type(tp: Any, defs: dict[str, Any]) -> dict[str, Any]:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        name = tp.__name__  # type: ignore[union-attr]
        if name not in defs:
            defs[name] = {}
            defs[name] = _object(tp, defs)  # type: ignore[arg-type]
        return {"$ref": f"#/$defs/{name}"}
    if origin in (types.UnionType, typing.Union):
        (inner,) = [a for a in typing.get_args(tp) if a is not type(None)]
        return {"anyOf": [_type(inner, defs), {"type": "null"}]}
    if origin is list:
        (item,) = typing.get_args(tp)
        return {"type": "array", "items": _type(item, defs)}
    if origin is dict:
        _, value = typing.get_args(tp)
        return {"type": "object", "additionalProperties": _type(value, defs)}
    if origin is Literal:
        return {"enum": list(typing.get_args(tp))}
    simple = {int: "integer", float: "number", str: "string", bool: "boolean"}
    if tp is bytes:
        return {"type": "string", "contentEncoding": "base64", "x-msgpack": "bin"}
    return {"type": simple[tp]}


def write_all(folder: str) -> list[str]:
    """Write every schema file into ``folder``; returns the paths written."""
    from pathlib import Path

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for cls in messages.TOP_LEVEL:
        path = out / f"{cls.SCHEMA}.json"  # type: ignore[attr-defined]
        path.write_text(schema_text(cls))
        paths.append(str(path))
    return paths
