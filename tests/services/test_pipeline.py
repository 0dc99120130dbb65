"""The in-process pipeline routes outputs by key expression, depth first, preserving order."""

from __future__ import annotations

from typing import Any

import pytest

from procmem.services.pipeline import InProcessPipeline, key_matches
from procmem.services.service import Service
from procmem.wire import keys, messages


@pytest.mark.parametrize(
    ("expr", "key", "expected"),
    [
        ("execution/**", "execution", True),
        ("execution/**", "execution/demo", True),
        ("execution/**", "executions", False),
        ("ack/*", "ack/voting", True),
        ("ack/*", "ack/voting/x", False),
        ("frame", "frame", True),
        ("frame", "frame/x", False),
    ],
)
def test_key_matches(expr: str, key: str, expected: bool) -> None:
    assert key_matches(expr, key) is expected


class Doubler(Service):
    """Turns each DemoControl into two Executions (a stand-in stage defined by the test)."""

    name = "doubler"
    inputs = ("demo/control",)
    outputs = (keys.EXECUTION,)

    def handle(self, key: str, msg: Any) -> list[tuple[keys.Topic, Any]]:
        return [
            (
                keys.EXECUTION,
                messages.Execution(
                    seq=2 * msg.seq + i,
                    stamp_ns=msg.stamp_ns,
                    object=msg.task,
                    action="grasp",
                    first_seq=0,
                    last_seq=0,
                    first_stamp_ns=0,
                    last_stamp_ns=0,
                    frames=1,
                    vote_share=1.0,
                ),
            )
            for i in range(2)
        ]


class Counter(Service):
    name = "counter"
    inputs = ("execution/**",)
    outputs = (keys.PROCEDURE_LEARNED,)

    def __init__(self) -> None:
        self.seen: list[int] = []

    def handle(self, key: str, msg: Any) -> list[tuple[keys.Topic, Any]]:
        self.seen.append(msg.seq)
        return []


def test_outputs_reach_subscribers_in_order() -> None:
    counter = Counter()
    pipe = InProcessPipeline([Doubler(), counter])
    marks = [
        messages.DemoControl(seq=i, stamp_ns=i, command="start", task="t", frame_seq=-1) for i in range(3)
    ]
    out = list(pipe.run(("demo/control", m) for m in marks))
    assert [p.key for p in out] == ["execution"] * 6
    assert counter.seen == [0, 1, 2, 3, 4, 5]
