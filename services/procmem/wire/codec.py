"""msgpack codec for the typed messages, with strict validation on the way in.

``encode(msg)`` gives the exact bytes put on the bus and the Zenoh encoding string;
``decode(payload, encoding)`` rejects anything that is not msgpack, misses a field, has a field of
the wrong type or carries an unknown schema name or major version, with a ``SchemaError`` whose
``kind`` lets a service count each kind of rejection separately. Nothing is filled in by default.

It also enforces what the JSON Schemas say about values, from the same field metadata they are
generated from: numeric bounds (``minimum``, ``maximum``, ``exclusiveMinimum``,
``exclusiveMaximum``), list lengths (``minItems``, ``maxItems``, per-item bounds under ``items``),
known values (``enum``) and byte lengths (``x-size``); every float must be finite. Then each
message's ``INVARIANTS`` (relations between fields a JSON Schema cannot state, such as a frame's
byte counts against its size) must hold. A value out of bounds is kind ``out_of_range``, a broken
invariant ``invariant``: the middle of the pipeline only ever sees messages that make sense.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any, Literal

import msgpack

from procmem.errors import SchemaError
from procmem.wire import messages

ENCODING_PREFIX = "application/msgpack;schema="
_SCHEMA_KEY = "schema"

Check = Callable[[Any, str], Any]
Constraints = Mapping[str, Any]

UPGRADES: dict[tuple[str, int], Callable[[dict[str, Any]], dict[str, Any]]] = {
    ("Frame", 1): lambda body: {**body, "gravity": None},
    ("TaskRecognition", 1): lambda body: {**body, "known": None},
}
"""Older majors that still decode: each turns a body of that version into the current one. Only a
major that added nullable fields can have one (its old payloads mean "unknown" there); anything
else stays a ``version`` error. Recordings keep the bytes they were made with."""


def encoding_of(cls: type[Any]) -> str:
    """The Zenoh encoding string of a message type: ``application/msgpack;schema=Name/major``."""
    return f"{ENCODING_PREFIX}{cls.SCHEMA}/{cls.MAJOR}"


def parse_encoding(encoding: str) -> tuple[str, int]:
    """Split an encoding string into (schema name, major); SchemaError if it is not procmem's."""
    if not encoding.startswith(ENCODING_PREFIX):
        raise SchemaError("?", f"encoding {encoding!r} is not {ENCODING_PREFIX}<Name>/<major>", "encoding")
    name, _, major = encoding[len(ENCODING_PREFIX) :].partition("/")
    if not major.isdigit():
        raise SchemaError(name, f"encoding {encoding!r} has no major version", "encoding")
    return name, int(major)


def to_dict(msg: Any) -> dict[str, Any]:
    """The plain map a message is packed as (nested messages become maps, tuples lists)."""
    return _mapper(type(msg))(msg)


Plain = Callable[[Any], Any]

_MAPPERS: dict[type[Any], Callable[[Any], dict[str, Any]]] = {}


def _mapper(cls: type[Any]) -> Callable[[Any], dict[str, Any]]:
    """The function mapping a message of ``cls`` to its plain map, built once from its field types
    (what each field can hold is known, so no value is inspected for nested messages)."""
    if cls not in _MAPPERS:
        hints = typing.get_type_hints(cls)
        fields = [(f.name, _plain_for(hints[f.name])) for f in dataclasses.fields(cls)]

        def mapper(msg: Any) -> dict[str, Any]:
            return {
                name: getattr(msg, name) if conv is None else conv(getattr(msg, name))
                for name, conv in fields
            }

        _MAPPERS[cls] = mapper
    return _MAPPERS[cls]


def _plain_for(tp: Any) -> Plain | None:
    """How a value of type ``tp`` becomes plain; None when it already is (a scalar, bytes, str)."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _mapper(tp)  # type: ignore[arg-type]
    if origin in (types.UnionType, typing.Union):
        inner = _plain_for(next(a for a in typing.get_args(tp) if a is not type(None)))
        return None if inner is None else lambda v: None if v is None else inner(v)
    if origin is list:
        item = _plain_for(typing.get_args(tp)[0])
        if item is None:
            return list
        return lambda v: [item(x) for x in v]
    if origin is dict:
        value = _plain_for(typing.get_args(tp)[1])
        return dict if value is None else lambda v: {k: value(x) for k, x in v.items()}
    return None


def encode(msg: Any) -> tuple[bytes, str]:
    """Pack a top-level message; returns (payload, zenoh encoding)."""
    cls = type(msg)
    body = to_dict(msg)
    body[_SCHEMA_KEY] = f"{cls.SCHEMA}/{cls.MAJOR}"
    return msgpack.packb(body, use_bin_type=True), encoding_of(cls)


def decode(payload: bytes, encoding: str | None = None, expected: type[Any] | None = None) -> Any:
    """Unpack and validate a payload into its message class.

    The schema named inside the payload wins; ``encoding`` (from Zenoh or an MCAP channel) and
    ``expected`` must agree with it when given.
    """
    try:
        body = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types for garbage input
        raise SchemaError(
            expected.SCHEMA if expected else "?", f"not msgpack ({exc})", "not_msgpack"
        ) from None
    if not isinstance(body, dict) or not isinstance(body.get(_SCHEMA_KEY), str):
        raise SchemaError("?", "payload is not a procmem message map", "not_message")
    name, _, major_text = body.pop(_SCHEMA_KEY).partition("/")
    cls = messages.BY_SCHEMA.get(name)
    if cls is None:
        raise SchemaError(name, "unknown message type", "unknown_type")
    major = int(major_text) if major_text.isdigit() else None
    upgrade = UPGRADES.get((name, major)) if major is not None else None
    if major != cls.MAJOR and upgrade is None:
        raise SchemaError(name, f"major version {major_text!r} is not {cls.MAJOR}", "version")
    if encoding is not None and parse_encoding(encoding) != (name, major):
        raise SchemaError(name, f"payload does not match encoding {encoding!r}", "encoding")
    if expected is not None and cls is not expected:
        raise SchemaError(name, f"expected {expected.SCHEMA}", "wrong_type")
    if upgrade is not None:
        body = upgrade(body)
    fast = _compiled(cls)
    if fast is not None:
        try:
            return fast(body)
        except Exception:  # any doubt: the reference check decides, and words the error
            pass
    return _checker(cls)(body, name)


def peek_seq(payload: bytes, expected: type[Any] | None = None) -> int | None:
    """The ``seq`` field of a payload that may not decode (to acknowledge a rejected message);
    with ``expected``, only if the payload names that message type (another type's seq means
    something else)."""
    try:
        body = msgpack.unpackb(payload, raw=False)
    except Exception:  # garbage: there is no seq to read
        return None
    if not isinstance(body, dict):
        return None
    if expected is not None and str(body.get(_SCHEMA_KEY, "")).partition("/")[0] != expected.SCHEMA:
        return None
    seq = body.get("seq")
    return seq if isinstance(seq, int) and not isinstance(seq, bool) and seq >= 0 else None


class _Doubt(Exception):
    """A compiled check is unsure of a value: the reference check decides."""


_COMPILED: dict[type[Any], Callable[[Any], Any] | None] = {}
_SCALARS = (bool, int, float, str, bytes)


def _compiled(cls: type[Any]) -> Callable[[Any], Any] | None:
    """The compiled check of ``cls`` (None: the reference check only).

    Generated once per message type from the same field types and metadata as the reference
    check (``_checker``), with every test inlined: it accepts only what the reference accepts and
    builds the same message (a float field given an int, a NaN, anything unusual raises, and the
    reference check then decides and words the error). The reference check builds a path string
    and calls a function per value; this is what frame-rate decoding costs (docs/bus.md).
    """
    if cls not in _COMPILED:
        try:
            _COMPILED[cls] = _compile(cls)
        except NotImplementedError:
            _COMPILED[cls] = None
    return _COMPILED[cls]


def _compile(cls: type[Any]) -> Callable[[Any], Any]:
    hints = typing.get_type_hints(cls)
    env: dict[str, Any] = {"_Doubt": _Doubt, "_cls": cls}
    lines = ["def check(body):", "    if type(body) is not dict: raise _Doubt"]
    fields = dataclasses.fields(cls)
    for i, f in enumerate(fields):
        lines.append(f"    v{i} = body[{f.name!r}]")
        lines += _value_lines(f"v{i}", hints[f.name], f.metadata, env, 1)
    lines.append("    msg = _cls(" + ", ".join(f"{f.name}=v{i}" for i, f in enumerate(fields)) + ")")
    for _, holds in getattr(cls, "INVARIANTS", ()):
        lines.append(f"    if not {_const(env, holds)}(msg): raise _Doubt")
    lines.append("    return msg")
    exec("\n".join(lines), env)  # noqa: S102 - source built above from the message's own field types
    return typing.cast(Callable[[Any], Any], env["check"])


def _const(env: dict[str, Any], value: Any) -> str:
    """A name for ``value`` in the generated code's namespace."""
    name = f"_k{len(env)}"
    env[name] = value
    return name


def _value_lines(var: str, tp: Any, constraints: Constraints, env: dict[str, Any], depth: int) -> list[str]:
    """Statements checking ``var`` (of type ``tp``), raising ``_Doubt``; a nested message is
    rebuilt in place."""
    pad, origin = "    " * depth, typing.get_origin(tp)
    doubt = "raise _Doubt"
    if dataclasses.is_dataclass(tp):
        inner = _compiled(tp)  # type: ignore[arg-type]
        if inner is None:
            raise NotImplementedError(tp)
        return [f"{pad}{var} = {_const(env, inner)}({var})"]
    if origin in (types.UnionType, typing.Union):
        inner_tp = next(a for a in typing.get_args(tp) if a is not type(None))
        return [f"{pad}if {var} is not None:", *_value_lines(var, inner_tp, constraints, env, depth + 1)]
    if origin is list:
        (item_tp,) = typing.get_args(tp)
        lo, hi = constraints.get("minItems", 0), constraints.get("maxItems")
        out = [
            f"{pad}if type({var}) is not list: {doubt}",
            f"{pad}if len({var}) < {lo!r}"
            + (f" or len({var}) > {hi!r}" if hi is not None else "")
            + f": {doubt}",
        ]
        if dataclasses.is_dataclass(item_tp):
            inner = _compiled(item_tp)  # type: ignore[arg-type]
            if inner is None:
                raise NotImplementedError(item_tp)
            return [*out, f"{pad}{var} = [{_const(env, inner)}(x) for x in {var}]"]
        item = f"x{depth}"
        body = _value_lines(item, item_tp, constraints.get("items", {}), env, depth + 1)
        if any(line.lstrip().startswith(f"{item} =") for line in body):
            raise NotImplementedError(tp)  # an item rebuilt in a loop would be lost
        return [*out, f"{pad}for {item} in {var}:", *body]
    if origin is dict:
        _, value_tp = typing.get_args(tp)
        key, value = f"k{depth}", f"y{depth}"
        body = _value_lines(value, value_tp, constraints.get("additionalProperties", {}), env, depth + 1)
        if any(line.lstrip().startswith(f"{value} =") for line in body):
            raise NotImplementedError(tp)
        return [
            f"{pad}if type({var}) is not dict: {doubt}",
            f"{pad}for {key}, {value} in {var}.items():",
            f"{pad}    if type({key}) is not str: {doubt}",
            *body,
        ]
    if origin is Literal:
        return [f"{pad}if {var} not in {_const(env, typing.get_args(tp))}: {doubt}"]
    if tp not in _SCALARS:
        raise NotImplementedError(tp)
    out = [f"{pad}if type({var}) is not {_const(env, tp)}: {doubt}"]
    if tp is float:
        out.append(f"{pad}if {var} - {var} != 0.0: {doubt}")  # inf and nan give nan
    ops = {"minimum": ">=", "maximum": "<=", "exclusiveMinimum": ">", "exclusiveMaximum": "<"}
    for name, op in ops.items():
        if name in constraints:
            out.append(f"{pad}if not {var} {op} {_const(env, constraints[name])}: {doubt}")
    if "enum" in constraints:
        out.append(f"{pad}if {var} not in {_const(env, constraints['enum'])}: {doubt}")
    if "x-size" in constraints:
        out.append(f"{pad}if len({var}) != {_const(env, constraints['x-size'])}: {doubt}")
    return out


_CHECKERS: dict[type[Any], Check] = {}


def _checker(cls: type[Any]) -> Check:
    if cls not in _CHECKERS:
        _CHECKERS[cls] = _build_checker(cls)
    return _CHECKERS[cls]


def _build_checker(cls: type[Any]) -> Check:
    hints = typing.get_type_hints(cls)
    fields = [(f.name, _check_for(hints[f.name], f.metadata)) for f in dataclasses.fields(cls)]
    names = {name for name, _ in fields}
    invariants: tuple[messages.Invariant, ...] = getattr(cls, "INVARIANTS", ())

    def check(body: Any, where: str) -> Any:
        if not isinstance(body, dict):
            raise SchemaError(where, f"expected a map, got {type(body).__name__}", "wrong_type")
        missing = [name for name in names if name not in body]
        if missing:
            raise SchemaError(where, f"missing field(s) {', '.join(sorted(missing))}", "missing_field")
        msg = cls(**{name: chk(body[name], f"{where}.{name}") for name, chk in fields})
        for rule, holds in invariants:
            if not holds(msg):
                raise SchemaError(where, f"breaks its invariant: {rule}", "invariant")
        return msg

    return check


def _check_for(tp: Any, constraints: Constraints) -> Check:
    """The check of one value of type ``tp`` with its schema ``constraints`` (field metadata)."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _checker(tp)  # type: ignore[arg-type]
    if origin in (types.UnionType, typing.Union):
        args = typing.get_args(tp)
        inner = _check_for(next(a for a in args if a is not type(None)), constraints)
        return lambda v, where: None if v is None else inner(v, where)
    if origin is list:
        (item_tp,) = typing.get_args(tp)
        item = _check_for(item_tp, constraints.get("items", {}))
        lo, hi = constraints.get("minItems", 0), constraints.get("maxItems")

        def check_list(v: Any, where: str) -> list[Any]:
            if not isinstance(v, list):
                raise SchemaError(where, f"expected a list, got {type(v).__name__}", "wrong_type")
            if len(v) < lo or hi is not None and len(v) > hi:
                want = f"{lo}" if lo == hi else f"{lo} to {hi if hi is not None else 'any'}"
                raise SchemaError(where, f"has {len(v)} items, expected {want}", "out_of_range")
            return [item(x, f"{where}[{i}]") for i, x in enumerate(v)]

        return check_list
    if origin is dict:
        _, value_tp = typing.get_args(tp)
        value = _check_for(value_tp, constraints.get("additionalProperties", {}))

        def check_map(v: Any, where: str) -> dict[str, Any]:
            if not isinstance(v, dict) or not all(isinstance(k, str) for k in v):
                raise SchemaError(where, f"expected a map of strings, got {type(v).__name__}", "wrong_type")
            return {k: value(x, f"{where}.{k}") for k, x in v.items()}

        return check_map
    if origin is Literal:
        allowed = typing.get_args(tp)

        def check_literal(v: Any, where: str) -> Any:
            if v not in allowed:
                raise SchemaError(where, f"{v!r} is not one of {list(allowed)}", "wrong_type")
            return v

        return check_literal
    return _bounded(_scalar(tp), constraints)


_BOUNDS: dict[str, tuple[Callable[[Any, Any], bool], str]] = {
    "minimum": (lambda v, b: v >= b, ">="),
    "maximum": (lambda v, b: v <= b, "<="),
    "exclusiveMinimum": (lambda v, b: v > b, ">"),
    "exclusiveMaximum": (lambda v, b: v < b, "<"),
}


def _bounded(check: Check, constraints: Constraints) -> Check:
    """``check`` followed by the numeric bounds, known values and byte length in ``constraints``."""
    bounds = [(name, bound, *_BOUNDS[name]) for name, bound in constraints.items() if name in _BOUNDS]
    known = constraints.get("enum")
    size = constraints.get("x-size")
    if not bounds and known is None and size is None:
        return check

    def check_bounded(v: Any, where: str) -> Any:
        value = check(v, where)
        for _name, bound, holds, op in bounds:
            if not holds(value, bound):
                raise SchemaError(where, f"{value!r} is not {op} {bound}", "out_of_range")
        if known is not None and value not in known:
            raise SchemaError(where, f"{value!r} is not one of {list(known)}", "unknown_value")
        if size is not None and len(value) != size:
            raise SchemaError(where, f"has {len(value)} bytes, expected {size}", "out_of_range")
        return value

    return check_bounded


def _scalar(tp: type[Any]) -> Check:
    accepted: tuple[type, ...] = (int, float) if tp is float else (tp,)

    def check(v: Any, where: str) -> Any:
        if isinstance(v, bool) and tp is not bool or not isinstance(v, accepted):
            raise SchemaError(where, f"expected {tp.__name__}, got {type(v).__name__}", "wrong_type")
        if tp is not float:
            return v
        number = float(typing.cast(float, v))
        if not math.isfinite(number):
            raise SchemaError(where, f"{v!r} is not a finite number", "out_of_range")
        return number

    return check
