"""The memory service: handle() on its own (demonstrations, cues, acks, queries, bad input), then
the real ``procmem run memory`` process over Zenoh, including SIGKILL and restart."""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest

from procmem.bus import Bus, Inbox, wait_for
from procmem.core.tasks import TASKS
from procmem.errors import StoreError
from procmem.persistence.store import MemoryStore
from procmem.services.memory import MemoryService
from procmem.wire import codec, keys, messages
from tests.conftest import procmem_cmd, round_trip
from tests.validate import validate_message, validate_payload

WATER = list(TASKS["water-flower"])
TOAST = list(TASKS["toast-bread"])


def execution(seq: int, pair: tuple[str, str]) -> messages.Execution:
    stamp = 1_000 + 10 * seq
    return messages.Execution(
        seq=seq,
        stamp_ns=stamp,
        object=pair[0],
        action=pair[1],
        first_seq=seq,
        last_seq=seq,
        first_stamp_ns=stamp,
        last_stamp_ns=stamp,
        frames=1,
        vote_share=1.0,
    )


def control(seq: int, command: str, task: str) -> messages.DemoControl:
    """A mark as voting forwards it: a start or reset opens a stream (frame_seq -1), an end closes it."""
    frame_seq = 0 if command == "end" else -1
    return messages.DemoControl(
        seq=seq,
        stamp_ns=5_000 + seq,
        command=command,  # type: ignore[arg-type]
        task=task,
        frame_seq=frame_seq,
    )


def demo(task: str, steps: list[tuple[str, str]], first: int = 0) -> list[tuple[str, Any]]:
    """A demonstration as voting forwards it: start, the executions, end."""
    out: list[tuple[str, Any]] = [("execution/demo", control(first, "start", task))]
    out += [("execution", execution(first + i, s)) for i, s in enumerate(steps)]
    return [*out, ("execution/demo", control(first + len(steps) + 1, "end", task))]


def cue(steps: list[tuple[str, str]], first: int = 100) -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = [("execution/demo", control(first, "reset", "cue"))]
    return out + [("execution", execution(first + i, s)) for i, s in enumerate(steps)]


def feed(service: MemoryService, stream: list[tuple[str, Any]]) -> list[Any]:
    out: list[Any] = []
    for key, msg in stream:
        out += [m for _, m in service.handle(key, msg)]
    return out


@pytest.fixture
def service(tmp_path: Path) -> MemoryService:
    return MemoryService(MemoryStore(tmp_path / "memory.sqlite3"))


def test_learn_then_recognise(service: MemoryService) -> None:
    learned = feed(service, demo("water-flower", WATER) + demo("toast-bread", TOAST, 10))
    assert [(m.name, m.procedure_id, m.created, m.demonstrations) for m in learned] == [
        ("water-flower", 0, True, 1),
        ("toast-bread", 1, True, 1),
    ]
    assert learned[0].sequence == [list(p) for p in WATER] and learned[0].stamp_ns == 5_005
    recs = feed(service, cue(TOAST[:2]))
    for m in learned + recs:
        validate_message(m)
    assert [r.name for r in recs] == ["toast-bread", "toast-bread"]
    last = recs[-1]
    assert last.cue == [list(p) for p in TOAST[:2]] and last.remaining == [list(p) for p in TOAST[2:]]
    assert last.sequence == [list(p) for p in TOAST] and last.stamp_ns == execution(101, TOAST[1]).stamp_ns
    assert round(last.candidates[0].activation, 4) == 0.4349
    assert [r.known for r in recs] == [True, True]
    unknown = feed(service, cue([("spaceship", "fly")], 200))[0]
    assert unknown.candidates == [] and unknown.known is False  # unknown: valid, empty, not known


def test_tuned_params_run_the_service(tmp_path: Path) -> None:
    """What ``procmem memory tune`` writes configures the service: every demonstration its own
    episode (no voting), the pooled readout, and a threshold that calls a new task unknown."""
    params = {"mode": "prefix", "alpha_f3": 10.0, "vote": 10.0, "episodes": True, "threshold": 0.9}
    service = MemoryService(MemoryStore(tmp_path / "memory.sqlite3"), params=params)
    out = feed(service, demo("water-flower", WATER) + demo("water-flower", WATER[:2], 10))
    assert [(m.procedure_id, m.created) for m in out] == [(0, True), (1, True)]
    recs = feed(service, cue(WATER[:2]) + cue([WATER[0], ("bread", "tilt")], 200))
    assert [(r.mode, r.name, r.known) for r in recs] == [
        ("prefix", "water-flower", True),
        ("prefix", "water-flower", True),
        ("prefix", "water-flower", True),
        ("prefix", "water-flower", False),  # an execution never demonstrated: familiarity 0.5
    ]
    for r in recs:
        validate_message(r)
    restarted = MemoryService(MemoryStore(tmp_path / "memory.sqlite3"), params=params)
    assert restarted.memory.n_procedures == 2  # the history replays with the same settings


def test_the_readout_of_each_cue_length_runs_the_service(tmp_path: Path) -> None:
    """``readout`` (tune's per cue length): the published mode is the one the cue's length used,
    a query naming a mode uses it for every length, and ``--recall`` sets one mode for all."""
    params = {"mode": "seed", "readout": [{"mode": "ordered", "threshold": 0.5}], "threshold": 0.9}
    service = MemoryService(MemoryStore(tmp_path / "memory.sqlite3"), params=params)
    feed(service, demo("water-flower", WATER))
    recs = feed(service, cue(WATER[:2]))
    assert [r.mode for r in recs] == ["ordered", "seed"]
    assert service.query("recall", "cue=watering_pot:grasp").mode == "ordered"
    assert service.query("recall", "cue=watering_pot:grasp;mode=prefix").mode == "prefix"
    args = argparse.Namespace(
        db=str(tmp_path / "other.sqlite3"), params=None, recall="prefix", top=5, demo_limit=64
    )
    path = tmp_path / "params.json"
    path.write_text(json.dumps(params))
    args.params = str(path)
    forced = MemoryService.from_args(args)
    assert (
        forced.memory.readout == [{"threshold": 0.5}] and forced.memory.recall_params(1)["mode"] == "prefix"
    )
    forced.close()


def test_same_name_demonstrations_are_consolidated_by_voting(service: MemoryService) -> None:
    noisy = [WATER[0], ("bottle", "move"), *WATER[2:]]
    out = feed(service, demo("water-flower", noisy) + demo("water-flower", WATER, 10))
    out += feed(service, demo("water-flower", WATER, 20))
    assert [(m.procedure_id, m.demonstrations) for m in out] == [(0, 1), (0, 2), (0, 3)]
    assert [m.sequence[1] for m in out] == [["bottle", "move"], ["bottle", "move"], ["watering_pot", "move"]]
    assert service.memory.n_procedures == 1


def test_empty_and_never_ending_demonstrations(service: MemoryService) -> None:
    assert feed(service, demo("nothing", [])) == []
    service.session.demo_limit = 3
    long = demo("long", WATER * 3)
    out = feed(service, long)
    assert [(m.name, len(m.sequence)) for m in out] == [("long", 3)]  # cut at the limit, rest ignored
    service.session.demo_limit = 64
    abandoned = demo("abandoned", WATER)[:-1]
    out = feed(service, abandoned + cue(WATER[:1]))
    assert [type(m).__name__ for m in out] == ["TaskRecognition"]
    assert (out[0].name, out[0].cue) == ("long", [list(WATER[0])])
    assert "abandoned" not in service.memory.names_  # discarded by the reset, not learned


def test_acks_wait_for_every_message_voting_emitted(service: MemoryService) -> None:
    stream = demo("water-flower", WATER)
    voting_ack = messages.Ack(
        seq=0,
        service="voting",
        frame_seq=40,
        controls=2,
        emitted=len(stream),
        stream=None,
        qos="deterministic",
        dropped={},
    )
    acks = []
    for key, msg in stream[:-1]:
        service.handle(key, msg)
        acks.append(service.ack(key, msg))
    assert service.handle("ack/voting", voting_ack) == []
    acks.append(service.ack("ack/voting", voting_ack))  # the end mark voting counted is not here yet
    service.handle(*stream[-1])
    acks.append(service.ack(*stream[-1]))
    assert acks[:-1] == [None] * len(stream)
    last = acks[-1]
    assert last is not None and (last.service, last.frame_seq, last.controls) == ("memory", 40, 2)


def test_queries(service: MemoryService) -> None:
    feed(service, demo("water-flower", WATER) + demo("toast-bread", TOAST, 10))
    listing = service.query("procedures", "")
    assert [p.name for p in listing.procedures] == ["water-flower", "toast-bread"]
    assert service.query("procedure/1", "").sequence == [list(p) for p in TOAST]
    rec = service.query("recall", "cue=bread:grasp,bread:move;mode=ordered")
    assert (rec.mode, rec.name, rec.remaining) == ("ordered", "toast-bread", [list(p) for p in TOAST[2:]])
    assert service.query("recall", "cue=bread:grasp&mode=seed").mode == "seed"
    assert service.query("recall", "cue=").candidates == []
    stats = service.query("stats", "")
    assert (stats.procedures, stats.executions, stats.learned) == (2, 8, 2)
    for bad in (
        ("procedure/9", ""),
        ("procedure/x", ""),
        ("recall", ""),
        ("recall", "cue=bread"),
        ("recall", "cue=a:b;mode=fast"),
        ("nope", ""),
    ):
        assert isinstance(service.query(*bad), messages.ReplyError), bad
    for m in (listing, rec, stats, service.query("nope", "")):
        validate_message(m)


@pytest.mark.slow
def test_corrupt_database_is_a_one_line_start_up_error(tmp_path: Path) -> None:
    db = tmp_path / "bad.sqlite3"
    db.write_bytes(b"garbage" * 200)
    with pytest.raises(StoreError):
        MemoryStore(db)
    done = subprocess.run(
        procmem_cmd("run", "memory", "--db", str(db), "-e", "tcp/127.0.0.1:9"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1].startswith("procmem: error:")
    assert db.read_bytes() == b"garbage" * 200


# -- over the real bus ------------------------------------------------------------------------


def start(router: Any, db: Path, *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        procmem_cmd("run", "memory", "--db", str(db), "-e", router.endpoint, "--namespace", "test", *args),
        stderr=subprocess.PIPE,
        text=True,
    )


def ask(bus: Bus, path: str) -> Any:
    assert bus.session is not None
    replies = list(bus.session.get(keys.memory_key("test", path), timeout=5))
    assert len(replies) == 1 and replies[0].ok is not None
    payload = replies[0].ok.payload.to_bytes()
    validate_payload(payload)
    return codec.decode(payload)


def procedures_or_none(bus: Bus) -> int | None:
    """The stored procedure count, or None while no memory service answers."""
    assert bus.session is not None
    for reply in bus.session.get(keys.memory_key("test", "stats"), timeout=1):
        if reply.ok is not None:
            return int(codec.decode(reply.ok.payload.to_bytes()).procedures)
    return None


class FilteredInbox:
    """An inbox view that skips keys outside ``wanted`` (the test's own publications)."""

    def __init__(self, inbox: Inbox, wanted: set[str]) -> None:
        self.inbox, self.wanted = inbox, wanted

    def get(self, timeout: float) -> tuple[str, bytes, str] | None:
        while (item := self.inbox.get(timeout)) is not None and item[0] not in self.wanted:
            pass
        return item


def collect(inbox: Any, bus: Bus, done: Any, timeout: float = 30) -> list[tuple[str, Any]]:
    got: list[tuple[str, Any]] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not done(got):
        item = inbox.get(timeout=0.2)
        if item is not None:
            validate_payload(item[1])
            got.append((item[0].removeprefix(bus.key("")), codec.decode(item[1])))
    return got


@pytest.mark.slow
def test_the_memory_process_learns_recognises_answers_and_survives_sigkill(router, bus_cfg, tmp_path) -> None:  # type: ignore[no-untyped-def]
    db = tmp_path / "memory.sqlite3"
    proc = start(router, db)
    try:
        with Bus(bus_cfg, "test-memory") as bus:
            assert wait_for(lambda: "memory" in bus.alive_services(0.5), 20)
            inbox = Inbox()
            bus.subscribe(
                [
                    bus.key(keys.TASK_RECOGNIZED.suffix),
                    bus.key(keys.PROCEDURE_LEARNED.suffix),
                    keys.ack_key("test", "memory"),
                ],
                inbox,
            )
            stream = demo("water-flower", WATER) + demo("toast-bread", TOAST, 10) + cue(TOAST[:3])
            for topic in (keys.EXECUTION, keys.EXECUTION_DEMO):  # declared up front, as voting does
                bus.publisher(topic)
            round_trip(bus, keys.ack_key("test", "memory"))
            for key, msg in stream:
                bus.publish_to(bus.key(key), msg)
            bus.publish_to(
                keys.ack_key("test", "voting"),
                messages.Ack(
                    seq=0,
                    service="voting",
                    frame_seq=99,
                    controls=5,
                    emitted=len(cue(TOAST[:3])),  # voting counts within the stream (the cue's)
                    stream=None,
                    qos="deterministic",
                    dropped={},
                ),
            )
            got = collect(inbox, bus, lambda g: len(g) == 6)  # 2 learned, 3 recognised, 1 ack
            learned = [m for k, m in got if k == keys.PROCEDURE_LEARNED.suffix]
            recs = [m for k, m in got if k == keys.TASK_RECOGNIZED.suffix]
            assert [m.name for m in learned] == ["water-flower", "toast-bread"]
            assert [(r.name, len(r.remaining)) for r in recs] == [
                ("toast-bread", 3),
                ("toast-bread", 2),
                ("toast-bread", 1),
            ]
            ack = next(m for k, m in got if k == "ack/memory")
            assert (ack.frame_seq, ack.controls) == (99, 5)  # acked once everything was processed
            assert [p.name for p in ask(bus, "procedures").procedures] == ["water-flower", "toast-bread"]
            assert ask(bus, "recall?cue=watering_pot:grasp").name == "water-flower"
            assert isinstance(ask(bus, "procedure/7"), messages.ReplyError)
            proc.send_signal(signal.SIGKILL)
            proc.wait(10)
            proc = start(router, db)
            # the killed process's liveliness token may linger: wait for the new one's answer instead
            assert wait_for(lambda: procedures_or_none(bus) == 2, 20)
            assert ask(bus, "procedure/1").sequence == [list(p) for p in TOAST]
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err


@pytest.mark.slow
def test_voting_and_memory_processes_learn_and_recognise_with_chained_acks(router, bus_cfg, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Observations -> voting -> memory over the bus; memory's Ack carries voting's watermark.

    As lockstep replay does, a new-stream mark (frame_seq -1) is published and acknowledged through
    memory before that stream's frames: arrival order across keys is not guaranteed.
    """
    from tests.services.test_voting import control as mark
    from tests.services.test_voting import demo_labels, observation

    pour = list(TASKS["pour-bottle"])
    streams: list[tuple[Any, list[tuple[str, Any]]]] = []
    for i, (task, steps) in enumerate((("water-flower", WATER), ("pour-bottle", pour))):
        labels = demo_labels(steps)
        frames = [("observation", observation(n, x)) for n, x in enumerate(labels)]
        streams.append(
            (
                mark(2 * i, "start", -1, task),
                [*frames, ("demo/control", mark(2 * i + 1, "end", len(labels) - 1, task))],
            )
        )
    cue_labels = demo_labels(pour[:2])
    streams.append(
        (mark(4, "reset", -1, "cue"), [("observation", observation(n, x)) for n, x in enumerate(cue_labels)])
    )
    procs = [
        start(router, tmp_path / "memory.sqlite3"),
        subprocess.Popen(
            procmem_cmd("run", "voting", "-e", router.endpoint, "--namespace", "test"),
            stderr=subprocess.PIPE,
            text=True,
        ),
    ]
    got: list[tuple[str, Any]] = []

    def acked(controls: int, frame_seq: int | None = None) -> Any:
        def done(new: list[tuple[str, Any]]) -> bool:
            acks = [m for k, m in got + new if k == "ack/memory"]
            return bool(acks) and acks[-1].controls >= controls and frame_seq in (None, acks[-1].frame_seq)

        return done

    try:
        with Bus(bus_cfg, "test-chain") as bus:
            assert wait_for(lambda: {"memory", "voting"} <= bus.alive_services(0.5), 20)
            everything = Inbox()
            # One subscription for the outputs and the ack, so they arrive in publication order
            # (each subscription has its own callback thread); keep only what memory publishes.
            outs = {keys.TASK_RECOGNIZED.suffix, keys.PROCEDURE_LEARNED.suffix, "ack/memory"}
            bus.subscribe([bus.key("**")], everything)
            inbox = FilteredInbox(everything, {bus.key(s) for s in outs})
            round_trip(bus, keys.ack_key(bus_cfg.namespace, "memory"))
            controls = 0
            for first, rest in streams:
                bus.publish_to(bus.key("demo/control"), first)
                controls += 1
                got += collect(inbox, bus, acked(controls))
                for key, msg in rest:
                    bus.publish_to(bus.key(key), msg)
                controls += key == "demo/control"
                got += collect(inbox, bus, acked(controls, rest[-1][1].seq if key == "observation" else None))
    finally:
        for proc in procs:
            proc.terminate()
            proc.communicate(timeout=10)
    learned = [m for k, m in got if k == keys.PROCEDURE_LEARNED.suffix]
    recs = [m for k, m in got if k == keys.TASK_RECOGNIZED.suffix]
    acks = [m for k, m in got if k == "ack/memory"]
    assert [(m.name, [tuple(p) for p in m.sequence]) for m in learned] == [
        ("water-flower", WATER),
        ("pour-bottle", pour),
    ]
    assert [(r.name, r.remaining) for r in recs] == [
        ("pour-bottle", [list(p) for p in pour[1:]]),
        ("pour-bottle", [list(p) for p in pour[2:]]),
    ]
    assert (acks[-1].frame_seq, acks[-1].controls) == (
        len(cue_labels) - 1,
        1,
    )  # counted within the cue stream


def test_the_memory_process_takes_tuned_params(router, bus_cfg, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The README's recipe: settings tuned on episodes, then the service runs with them."""

    episodes = [
        {"task": name, "executions": [list(p) for p in steps]}
        for name, steps in TASKS.items()
        for _ in range(3)
    ]
    (tmp_path / "episodes.json").write_text(json.dumps(episodes))
    tuned = subprocess.run(
        procmem_cmd(
            "memory", "tune", "--dataset", "episodes", "--data", "episodes.json", "-o", "params.json"
        ),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert tuned.returncode == 0, tuned.stderr
    params = json.loads((tmp_path / "params.json").read_text())
    assert params["episodes"] is True and 0.0 <= params["threshold"] <= 1.0
    bad = tmp_path / "bad.json"
    for text in ("[1, 2]", '{"mode": "sideways"}', '{"speed": 3}', "{oops"):
        bad.write_text(text)
        done = subprocess.run(
            procmem_cmd("run", "memory", "--params", str(bad), "-e", router.endpoint),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 2 and done.stderr.startswith("procmem: error: invalid --params"), (
            done.stderr
        )
        assert len(done.stderr.strip().splitlines()) == 1
    proc = start(router, tmp_path / "m.sqlite3", "--params", str(tmp_path / "params.json"))
    try:
        with Bus(bus_cfg, "test-memory-params") as bus:
            assert wait_for(lambda: "memory" in bus.alive_services(0.5), 20)
            rec = ask(bus, "recall?cue=watering_pot:grasp")
            mode = ({"mode": params["mode"]} | (params.get("readout") or [{}])[0])[
                "mode"
            ]  # a 1-execution cue
            assert (rec.mode, rec.known, rec.candidates) == (mode, False, [])  # nothing learned yet
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err


@pytest.mark.slow
def test_a_damaged_database_stops_memory_with_one_line_and_up_does_not_restart_it(tmp_path: Path) -> None:
    """Issue 13, failure 6: the start-up error printed twice and ``procmem up`` crash-restarted
    memory for 60 s; a 0-byte file was silently re-initialised."""
    import os

    from tests.conftest import ROOT, free_port

    db = tmp_path / "empty.sqlite3"
    db.write_bytes(b"")
    done = subprocess.run(
        procmem_cmd("run", "memory", "--db", str(db), "-e", "tcp/127.0.0.1:9"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        f"procmem: error: {db}: empty file, not a procmem memory database (remove it to start a new memory)"
    ]
    env = {**os.environ, "PROCMEM_PORT": str(free_port()), "PROCMEM_DB": str(db), "PROCMEM_LOG": "warning"}
    up = subprocess.run(
        procmem_cmd("up", "memory"), cwd=ROOT, env=env, capture_output=True, text=True, timeout=120
    )
    assert up.returncode != 0
    memory_lines = [line for line in up.stdout.splitlines() if line.startswith("memory")]
    assert sum("empty file" in line for line in memory_lines) == 1, up.stdout
    assert not any("restart" in line for line in memory_lines), up.stdout
    assert db.read_bytes() == b""
