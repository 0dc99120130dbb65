"""The README's app examples (eclipse-zenoh + msgpack only) work against a live pipeline.

The memory is taught through the executions key (what voting publishes), so the example's output
does not depend on how well perception does on a particular recording.
"""

from __future__ import annotations

import queue
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import pytest

from procmem.bus import Bus
from procmem.core.tasks import TASKS
from procmem.wire import keys, messages
from tests.conftest import ROOT
from tests.e2e.conftest import Pipeline

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds


def example(name: str, endpoint: str, *flags: str) -> list[str]:
    """The example as written, run with this test's router endpoint (``-e``) and ``flags``."""
    return [sys.executable, str(ROOT / "examples" / name), "-e", endpoint, *flags]


def mark(seq: int, command: str, task: str) -> messages.DemoControl:
    return messages.DemoControl(seq=seq, stamp_ns=seq, command=command, task=task, frame_seq=-1)  # type: ignore[arg-type]


def execution(seq: int, obj: str, action: str) -> messages.Execution:
    return messages.Execution(
        seq=seq,
        stamp_ns=seq,
        object=obj,
        action=action,
        first_seq=0,
        last_seq=0,
        first_stamp_ns=seq,
        last_stamp_ns=seq,
        frames=5,
        vote_share=1.0,
    )


def teach(bus: Bus) -> int:
    """Demonstrate pour-bottle and toast-bread; returns the next execution seq."""
    seq = 0
    for n, task in enumerate(("pour-bottle", "toast-bread")):
        bus.publish(keys.EXECUTION_DEMO, mark(2 * n, "start", task))
        for obj, action in TASKS[task]:
            bus.publish(keys.EXECUTION, execution(seq, obj, action))
            seq += 1
        bus.publish(keys.EXECUTION_DEMO, mark(2 * n + 1, "end", task))
    return seq


def cue(bus: Bus, task: str, steps: int, seq: int, mark_seq: int) -> int:
    """A reset, then the first ``steps`` executions of ``task``; returns the next execution seq."""
    bus.publish(keys.EXECUTION_DEMO, mark(mark_seq, "reset", task))
    for obj, action in TASKS[task][:steps]:
        bus.publish(keys.EXECUTION, execution(seq, obj, action))
        seq += 1
    return seq


class Lines:
    """A process's stdout lines as they come, read by one thread (select() cannot see lines
    already in the pipe's read buffer); ``take`` never hangs."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        stdout = proc.stdout
        self.queue: queue.Queue[str] = queue.Queue()

        def pump() -> None:
            for line in stdout:
                self.queue.put(line)

        threading.Thread(target=pump, daemon=True).start()

    def take(self, wanted: Callable[[str], bool], n: int, timeout_s: float) -> list[str]:
        """The next ``n`` lines for which ``wanted`` holds (others are skipped), or fewer at the timeout."""
        out: list[str] = []
        deadline = time.monotonic() + timeout_s
        while len(out) < n and (left := deadline - time.monotonic()) > 0:
            try:
                line = self.queue.get(timeout=left)
            except queue.Empty:
                break
            if wanted(line):
                out.append(line)
        return out


WARM_UP_S = 0.5
"""How long one warm-up cue waits for the example to print it before cueing again."""


def check_examples(teacher: Bus, endpoint: str, *flags: str) -> None:
    """Both examples against the pipeline at ``endpoint``; ``teacher`` publishes on voting's keys."""
    sub = subprocess.Popen(example("subscribe_task.py", endpoint, *flags), stdout=subprocess.PIPE, text=True)
    lines = Lines(sub)
    try:
        # memory hears of the example's subscription a moment after the router: cue pour-bottle
        # until a recognition reaches the example (those lines are skipped below)
        seq, marks = cue(teacher, "pour-bottle", 1, teach(teacher), 4), 5
        deadline = time.monotonic() + 30
        while not lines.take(lambda line: True, 1, WARM_UP_S):
            assert time.monotonic() < deadline, "no recognition ever reached the example"
            seq, marks = cue(teacher, "pour-bottle", 1, seq, marks), marks + 1
        cue(teacher, "toast-bread", 2, seq, marks)
        got = lines.take(lambda line: line.startswith("toast-bread"), 2, timeout_s=30)
    finally:
        sub.terminate()
        sub.wait(10)
    assert got[0].startswith("toast-bread 0.206 known next: [['bread', 'move'], ['bread', 'put_down']"), got
    assert got[1] == "toast-bread 0.4349 known next: [['bread', 'put_down'], ['toaster', 'push_down']]\n", got

    query = subprocess.run(
        example("query_memory.py", endpoint, *flags), capture_output=True, text=True, timeout=60
    )
    assert query.returncode == 0, query.stderr
    assert query.stdout == "pour-bottle then [['bottle', 'tilt'], ['bottle', 'put_down']]\n", query.stdout


def test_subscriber_and_queryable_examples(pipeline: Pipeline) -> None:
    with Bus(pipeline.cfg, "e2e-examples") as bus:
        check_examples(bus, pipeline.cfg.connect[0])
