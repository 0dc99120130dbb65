"""``procmem watch``: decoded lines for live messages, rejections shown, never a crash."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from typing import Any

import pytest

from procmem.bus import Bus, BusConfig, wait_for
from procmem.cli.watch import key_expr, line
from procmem.wire import codec, keys, messages
from tests.conftest import Router, procmem_cmd
from tests.examples import EXAMPLES

ENV = {**os.environ, "PROCMEM_LOG": "info"}
BAD_FRAME = b"\xc1 not msgpack"
FRAME_ENCODING = codec.encoding_of(messages.Frame)


def start_watch(router: Router, *args: str) -> subprocess.Popen[str]:
    """``procmem watch ARGS`` on the test namespace, returned once it is listening."""
    proc = subprocess.Popen(
        procmem_cmd("watch", *args, "-e", router.endpoint, "-n", "test"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    assert proc.stderr is not None
    for err in proc.stderr:
        if "watch: listening on" in err:
            return proc
    proc.kill()
    raise AssertionError(f"watch never listened: {proc.communicate()}")


def publish_when_heard(bus: Bus, items: list[tuple[str, bytes, str]]) -> None:
    """Put each payload once the watcher's subscription has reached this session."""
    for key, _, _ in items:
        pub = bus.declare_publisher(key)
        assert wait_for(lambda pub=pub: pub.matching_status.matching, 10)
    for key, payload, encoding in items:
        bus.put(key, payload, encoding)


def encoded(suffix: str, msg: Any) -> tuple[str, bytes, str]:
    return (f"{keys.ROOT}/test/{suffix}", *codec.encode(msg))


@pytest.mark.slow
def test_watch_prints_one_decoded_line_per_message_and_survives_garbage(router: Router) -> None:
    proc = start_watch(router, "--count", "4")
    items = [
        encoded("frame", EXAMPLES[messages.Frame]),
        (f"{keys.ROOT}/test/frame", BAD_FRAME, FRAME_ENCODING),
        encoded("execution", EXAMPLES[messages.Execution]),
        encoded("demo/control", EXAMPLES[messages.DemoControl]),
    ]
    with Bus(BusConfig(connect=(router.endpoint,), namespace="test"), "test") as bus:
        publish_when_heard(bus, items)
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    lines = out.splitlines()
    assert len(lines) == 4, lines
    by_key: dict[str, list[str]] = {}
    for text in lines:
        by_key.setdefault(text.split(" ", 1)[0], []).append(text)
    frame_ok, frame_bad = sorted(by_key["procmem/test/frame"], key=lambda s: "REJECTED" in s)
    assert frame_ok.startswith("procmem/test/frame Frame/2 seq=3 ")
    assert "color=<6 bytes>" in frame_ok and "depth=<4 bytes>" in frame_ok and "width=2" in frame_ok
    assert frame_bad.startswith("procmem/test/frame REJECTED (not_msgpack): ")
    (execution,) = by_key["procmem/test/execution"]
    ex = EXAMPLES[messages.Execution]
    assert f"Execution/1 seq={ex.seq} " in execution and f"object={ex.object} action={ex.action}" in execution
    (mark,) = by_key["procmem/test/demo/control"]
    assert "DemoControl/1 seq=0 " in mark and "command=start task=pour-bottle frame_seq=-1" in mark


@pytest.mark.slow
def test_watch_json_gives_full_messages(router: Router) -> None:
    proc = start_watch(router, "frame", "--count", "2", "--json")
    frame = EXAMPLES[messages.Frame]
    items = [encoded("frame", frame), (f"{keys.ROOT}/test/frame", BAD_FRAME, FRAME_ENCODING)]
    with Bus(BusConfig(connect=(router.endpoint,), namespace="test"), "test") as bus:
        publish_when_heard(bus, items)
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    rows = sorted((json.loads(text) for text in out.splitlines()), key=lambda r: "rejected" in r)
    assert rows[0]["schema"] == "Frame/2" and rows[0]["key"] == "procmem/test/frame"
    assert rows[0]["message"]["width"] == frame.width and rows[0]["message"]["color"] == "AQIDBAUG"
    assert rows[1]["rejected"] == "not_msgpack"


def test_watch_exits_0_on_ctrl_c(router: Router) -> None:
    proc = start_watch(router)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err


def test_keys_are_absolute_or_under_the_namespace() -> None:
    assert key_expr("task/recognized", "lab") == "procmem/lab/task/recognized"
    assert key_expr("**", "lab") == "procmem/lab/**"
    assert key_expr("procmem/other/execution/**", "lab") == "procmem/other/execution/**"


def test_lines_summarise_bytes_and_long_lists() -> None:
    hyp = EXAMPLES[messages.Hypotheses]
    text = line("k", *codec.encode(hyp))
    assert text.startswith("k Hypotheses/1 seq=3 ")
    assert (
        "objects=[2 items]" in text and "patch=<1024 bytes>" in text and "plane=[0.0,-0.7,-0.7,0.6]" in text
    )
    assert line("k", b"", FRAME_ENCODING).startswith("k REJECTED (")


@pytest.mark.slow
def test_a_bad_key_expression_is_one_line(router: Router) -> None:
    proc = subprocess.run(
        procmem_cmd("watch", "a//b", "-e", router.endpoint), capture_output=True, text=True, timeout=20
    )
    assert proc.returncode == 2
    assert (
        proc.stderr.strip()
        .splitlines()[-1]
        .startswith("procmem: error: invalid key expression 'procmem/default/a//b': ")
    )
    assert "procmem: error:" not in "".join(proc.stderr.strip().splitlines()[:-1])


def test_sequences_are_printed_in_full_as_object_action_pairs() -> None:
    """Issue 13, failure 7: learned sequences used to print as ``[4 items]``."""
    steps = [
        ["bottle", "grasp"],
        ["bottle", "move"],
        ["bottle", "tilt"],
        ["bottle", "put_down"],
        ["cup", "move"],
    ]
    learned = messages.ProcedureLearned(
        seq=0, stamp_ns=1, procedure_id=2, name="pour-bottle", sequence=steps, demonstrations=3, created=False
    )
    text = line("procmem/test/procedure/learned", *codec.encode(learned))
    assert "sequence=[bottle:grasp bottle:move bottle:tilt bottle:put_down cup:move]" in text, text
    rec = EXAMPLES[messages.TaskRecognition]
    text = line("procmem/test/task/recognized", *codec.encode(rec))
    assert "cue=[bottle:grasp]" in text and "remaining=[bottle:move]" in text, text
    assert "candidates=[pour-bottle T=0.206 m=0.729]" in text, text
