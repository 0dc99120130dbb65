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
from pathlib import Path

from procmem.bus import Bus, wait_for
from procmem.core.tasks import TASKS
from procmem.wire import keys, messages
from tests.conftest import ROOT
from tests.e2e.conftest import Pipeline

DEFAULT = "tcp/127.0.0.1:7447"


def example(name: str, pipeline: Pipeline, tmp_path: Path) -> Path:
    """The example as written, pointed at this test's router port."""
    text = (ROOT / "examples" / name).read_text()
    assert DEFAULT in text and len(text.splitlines()) < 15
    path = tmp_path / name
    path.write_text(text.replace(DEFAULT, f"tcp/127.0.0.1:{pipeline.port}"))
    return path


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


def teach_and_cue(bus: Bus) -> None:
    """Demonstrate pour-bottle and toast-bread, then cue the first two steps of toast-bread."""
    seq = 0
    for n, task in enumerate(("pour-bottle", "toast-bread")):
        bus.publish(keys.EXECUTION_DEMO, mark(2 * n, "start", task))
        for obj, action in TASKS[task]:
            bus.publish(keys.EXECUTION, execution(seq, obj, action))
            seq += 1
        bus.publish(keys.EXECUTION_DEMO, mark(2 * n + 1, "end", task))
    bus.publish(keys.EXECUTION_DEMO, mark(4, "reset", "toast-bread"))
    for obj, action in TASKS["toast-bread"][:2]:
        bus.publish(keys.EXECUTION, execution(seq, obj, action))
        seq += 1


def read_lines(proc: subprocess.Popen[str], n: int, timeout_s: float) -> list[str]:
    """Up to ``n`` lines of ``proc``'s stdout, giving up after ``timeout_s`` (never hangs).

    A reader thread, not select(): select cannot see lines already in the pipe's read buffer.
    """
    assert proc.stdout is not None
    stdout = proc.stdout
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in stdout], daemon=True).start()
    out: list[str] = []
    deadline = time.monotonic() + timeout_s
    while len(out) < n and (left := deadline - time.monotonic()) > 0:
        try:
            out.append(lines.get(timeout=left))
        except queue.Empty:
            break
    return out


def test_subscriber_and_queryable_examples(pipeline: Pipeline, tmp_path: Path) -> None:
    sub = subprocess.Popen(
        [sys.executable, str(example("subscribe_task.py", pipeline, tmp_path))],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        with Bus(pipeline.cfg, "e2e-examples") as bus:
            probe = bus.publisher(keys.TASK_RECOGNIZED)  # matches only the example's subscriber
            assert wait_for(lambda: probe.matching_status, timeout_s=30), "example never subscribed"
            time.sleep(1.0)  # the subscription reaches the memory's session a moment after ours
            teach_and_cue(bus)
            lines = read_lines(sub, 2, timeout_s=30)
    finally:
        sub.terminate()
        sub.wait(10)
    assert lines[0].startswith("toast-bread 0.206 next: [['bread', 'move'], ['bread', 'put_down']"), lines
    assert lines[1] == "toast-bread 0.4349 next: [['bread', 'put_down'], ['toaster', 'push_down']]\n", lines

    query = subprocess.run(
        [sys.executable, str(example("query_memory.py", pipeline, tmp_path))],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert query.returncode == 0, query.stderr
    assert query.stdout == "pour-bottle then [['bottle', 'tilt'], ['bottle', 'put_down']]\n", query.stdout
