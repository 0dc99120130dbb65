"""The memory's query syntax, parsed without a memory or a bus."""

from __future__ import annotations

import pytest

from procmem.adapters.memory import Query, parse_query
from procmem.wire.messages import ReplyError


@pytest.mark.parametrize(
    ("path", "params", "query"),
    [
        ("procedures", "", Query("procedures")),
        ("stats", "", Query("stats")),
        ("procedure/3", "", Query("procedure", procedure="3")),
        (
            "recall",
            "cue=bottle:grasp,bottle:move",
            Query("recall", cue=[("bottle", "grasp"), ("bottle", "move")]),
        ),
        ("recall", "cue=a:b&mode=ordered", Query("recall", cue=[("a", "b")], mode="ordered")),
        ("recall", "cue=a:b;mode=prefix", Query("recall", cue=[("a", "b")], mode="prefix")),
        ("recall", "cue=x:y:grasp", Query("recall", cue=[("x:y", "grasp")])),
    ],
)
def test_queries(path: str, params: str, query: Query) -> None:
    assert parse_query(path, params, "seed") == query


@pytest.mark.parametrize(
    ("path", "params", "error"),
    [
        ("procedure/x", "", "no procedure 'x'"),
        ("recall", "", "recall needs cue="),
        ("recall", "cue=a:b;mode=fast", "mode must be one of seed, ordered, prefix"),
        ("recall", "cue=grasp", "is not object:action"),
        ("nothing", "", "unknown memory query 'nothing'"),
    ],
)
def test_bad_queries_are_reply_errors(path: str, params: str, error: str) -> None:
    reply = parse_query(path, params, "seed")
    assert isinstance(reply, ReplyError) and error in reply.error
