"""The generated ACL on a real router over real mTLS sessions (each case with a positive control).

The router is ``procmem run router -c DIR/router.json5``; clients are plain Zenoh sessions opened
from the generated ``DIR/<identity>.json5``, as any app would. A message the ACL should drop is sent
before an allowed one on the same path; seeing the allowed one alone shows the first was dropped
(the router forwards one link's messages in order).
"""

from __future__ import annotations

import json
import queue
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import zenoh

from procmem.secure.config import config_path, write_deployment
from procmem.wire import keys
from tests.conftest import free_port, procmem_cmd

NS = "test"
OPEN_TIMEOUT_MS = 3000
RECEIVE_S = 10.0


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("certs")
    write_deployment(folder, ("app",))
    return folder


@pytest.fixture(scope="module")
def endpoint(certs: Path) -> Iterator[str]:
    endpoint = f"tls/127.0.0.1:{free_port()}"
    proc = subprocess.Popen(
        procmem_cmd("run", "router", "-c", str(config_path(certs, "router")), "-l", endpoint),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        yield endpoint
    finally:
        proc.terminate()
        proc.wait(10)


Open = Callable[[str], zenoh.Session]


@pytest.fixture
def open_as(certs: Path, endpoint: str) -> Iterator[Open]:
    """Open a client session with an identity's generated config (retrying until the router listens)."""
    sessions: list[zenoh.Session] = []

    def open_as(identity: str) -> zenoh.Session:
        conf = zenoh.Config.from_file(str(config_path(certs, identity)))
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        conf.insert_json5("connect/timeout_ms", str(OPEN_TIMEOUT_MS * 3))
        conf.insert_json5("scouting/multicast/enabled", "false")
        session = zenoh.open(conf)
        sessions.append(session)
        return session

    yield open_as
    for s in reversed(sessions):
        s.close()


def key(suffix: str) -> str:
    return f"{keys.ROOT}/{NS}/{suffix}"


def _receiver(session: zenoh.Session, expr: str) -> queue.Queue[bytes]:
    got: queue.Queue[bytes] = queue.Queue()
    session.declare_subscriber(expr, lambda s: got.put(s.payload.to_bytes()))
    return got


@pytest.fixture
def flush(open_as: Open) -> Callable[[zenoh.Session, str], None]:
    """``flush(session, identity)`` returns once the router has routed all ``session`` sent so far.

    The session sends something its identity may send and the test waits until it is delivered:
    a service its ack (the source identity may read acks), the source a demonstration mark (voting
    reads them), an app a memory query (answered by a memory-identity session).
    """
    acks = _receiver(open_as("capture"), keys.ack_key(NS, "*"))
    marks = _receiver(open_as("voting"), key(keys.DEMO_CONTROL.suffix))
    open_as("memory").declare_queryable(key("memory/flush"), lambda q: q.reply(str(q.key_expr), b"flushed"))

    def flush(session: zenoh.Session, identity: str) -> None:
        if identity == "app":
            answers = [
                r.ok.payload.to_bytes() for r in session.get(key("memory/flush"), timeout=RECEIVE_S) if r.ok
            ]
            assert answers == [b"flushed"]
            return
        marker = f"flush {identity}".encode()
        got = marks if identity == "capture" else acks
        session.put(
            key(keys.DEMO_CONTROL.suffix) if identity == "capture" else keys.ack_key(NS, identity), marker
        )
        assert got.get(timeout=RECEIVE_S) == marker

    return flush


Flush = Callable[[zenoh.Session, str], None]


@pytest.mark.slow
def test_a_client_without_a_certificate_is_refused(certs: Path, endpoint: str, open_as: Open) -> None:
    open_as("monitor")  # the router is up and takes a client with a certificate
    plain = zenoh.Config()
    plain.insert_json5("mode", '"client"')
    plain.insert_json5("connect/endpoints", json.dumps([endpoint]))
    plain.insert_json5("connect/timeout_ms", str(OPEN_TIMEOUT_MS))
    plain.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(certs / "ca.pem")))
    with pytest.raises(zenoh.ZError):
        zenoh.open(plain)
    tcp = zenoh.Config()
    tcp.insert_json5("mode", '"client"')
    tcp.insert_json5("connect/endpoints", json.dumps([endpoint.replace("tls/", "tcp/")]))
    tcp.insert_json5("connect/timeout_ms", str(OPEN_TIMEOUT_MS))
    with pytest.raises(zenoh.ZError):
        zenoh.open(tcp)


@pytest.mark.parametrize(
    ("intruder", "suffix", "owner", "listener"),
    [
        ("app", "task/recognized", "memory", "app"),
        ("app", "execution", "voting", "memory"),
        ("segmentation", "observation", "recognition", "voting"),
        ("voting", "procedure/learned", "memory", "app"),
        ("capture", "hypotheses", "segmentation", "recognition"),
        ("memory", "frame", "capture", "segmentation"),
    ],
)
def test_only_the_owner_publishes_its_keys(
    open_as: Open, flush: Flush, intruder: str, suffix: str, owner: str, listener: str
) -> None:
    got = _receiver(open_as(listener), key(suffix))
    fake, real = open_as(intruder), open_as(owner)
    fake.put(key(suffix), b"fake")
    flush(fake, intruder)
    flush(real, owner)
    real.declare_publisher(key(suffix)).put(b"real")  # declared, as procmem publishes
    assert got.get(timeout=RECEIVE_S) == b"real"
    assert got.empty()


@pytest.mark.parametrize("intruder", ["app", "segmentation", "capture"])
def test_no_one_else_holds_a_services_token(open_as: Open, flush: Flush, intruder: str) -> None:
    tokens: queue.Queue[str] = queue.Queue()
    open_as("monitor").liveliness().declare_subscriber(
        keys.alive_key(NS, "*"), lambda s: tokens.put(str(s.key_expr))
    )
    fake = open_as(intruder)
    fake.liveliness().declare_token(keys.alive_key(NS, "memory"))
    flush(fake, intruder)
    real = open_as("voting")
    real.liveliness().declare_token(keys.alive_key(NS, "voting"))
    flush(real, "voting")
    assert tokens.get(timeout=RECEIVE_S) == keys.alive_key(NS, "voting")
    assert set(tokens.queue) <= {keys.alive_key(NS, "voting")}  # a repeated PUT happens (zenoh#2071)


@pytest.mark.parametrize("intruder", ["app", "voting"])
def test_only_memory_answers_memory_queries(open_as: Open, flush: Flush, intruder: str) -> None:
    fake = open_as(intruder)
    fake.declare_queryable(keys.memory_key(NS), lambda q: q.reply(str(q.key_expr), b"fake"))
    real = open_as("memory")
    real.declare_queryable(keys.memory_key(NS, "stats"), lambda q: q.reply(str(q.key_expr), b"real"))
    flush(real, "memory")
    flush(fake, intruder)
    app = open_as("app")
    answers = [
        r.ok.payload.to_bytes()
        for r in app.get(
            keys.memory_key(NS, "stats"),
            target=zenoh.QueryTarget.ALL,
            consolidation=zenoh.ConsolidationMode.NONE,
            timeout=RECEIVE_S,
        )
        if r.ok
    ]
    assert answers == [b"real"]


def test_an_app_sees_only_its_keys(open_as: Open, flush: Flush) -> None:
    app = open_as("app")
    tasks, executions = _receiver(app, key("task/recognized")), _receiver(app, key("execution"))
    voting, memory = open_as("voting"), open_as("memory")
    voting.put(key("execution"), b"execution")
    flush(voting, "voting")
    flush(memory, "memory")
    memory.declare_publisher(key("task/recognized")).put(b"task")
    assert tasks.get(timeout=RECEIVE_S) == b"task"
    assert executions.empty()
    monitor_view = app.liveliness().get(keys.alive_key(NS, "*"), timeout=RECEIVE_S)
    assert [r for r in monitor_view if r.ok is not None] == []
