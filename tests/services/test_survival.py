"""No message kills a service (issue 13, failure 2): a Frame with ``depth_scale`` 0 or sizes that do
not match its bytes, Hypotheses with a 7-byte patch, each used to give a traceback; the service
exited, and a lockstep replay stalled on that one frame for 60 s. Now the codec rejects them, the
service counts and acknowledges each as rejected, and keeps serving the next message."""

from __future__ import annotations

import dataclasses
import subprocess
import time
from typing import Any

import msgpack

from procmem.bus import Bus, Inbox, wait_for
from procmem.wire import codec, keys, messages
from tests.conftest import procmem_cmd
from tests.examples import EXAMPLES
from tests.services.perception import scene_frame


def broken(msg: Any, **changes: Any) -> tuple[bytes, str]:
    """``msg``'s payload with some fields replaced, packed without the codec's checks."""
    payload, encoding = codec.encode(msg)
    body = msgpack.unpackb(payload, raw=False)
    body.update(changes)
    return msgpack.packb(body, use_bin_type=True), encoding


def survives(
    router: Any, bus_cfg: Any, service: str, key: str, payloads: list[tuple[bytes, str]]
) -> tuple[messages.Ack, str]:
    """Publish ``payloads`` on ``key`` to a ``procmem run SERVICE`` process; its ack of the last one,
    and what ``procmem health`` says of it then."""
    flags = ("-e", router.endpoint, "--namespace", bus_cfg.namespace)
    proc = subprocess.Popen(
        procmem_cmd("run", service, *flags),
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        with Bus(bus_cfg, "test") as bus:
            assert wait_for(lambda: service in bus.alive_services(0.5), 30)
            inbox = Inbox()
            ack_key = keys.ack_key(bus_cfg.namespace, service)
            bus.subscribe([ack_key], inbox)
            for reply in bus._session().get(ack_key, timeout=5.0):  # our subscription is in place
                assert reply is not None
            for payload, encoding in payloads:
                bus.put(bus.key(key), payload, encoding)
            last = len(payloads) - 1
            acks: list[messages.Ack] = []
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not (acks and acks[-1].frame_seq >= last):
                item = inbox.get(timeout=0.2)
                if item is not None:
                    acks.append(codec.decode(item[1]))
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            assert acks and acks[-1].frame_seq == last, acks
            assert [a.frame_seq for a in acks] == list(range(len(payloads)))
            health = subprocess.run(procmem_cmd("health", service, *flags), capture_output=True, text=True)
            assert health.returncode == 0, health.stdout + health.stderr
            return acks[-1], health.stdout.strip()
    finally:
        proc.terminate()
        proc.communicate(timeout=15)


def test_bad_frames_are_counted_acknowledged_and_survived(router, bus_cfg) -> None:  # type: ignore[no-untyped-def]
    ack, health = survives(
        router,
        bus_cfg,
        "segmentation",
        "frame",
        [
            broken(scene_frame(0), depth_scale=0.0),
            broken(scene_frame(1), width=-320),
            broken(scene_frame(2), width=3),
            codec.encode(scene_frame(3)),
        ],
    )
    assert ack.dropped == {"rejected:out_of_range": 2, "rejected:invariant": 1}
    assert health == (
        f"segmentation: healthy ({keys.alive_key(bus_cfg.namespace, 'segmentation')} seen); last ack: "
        "frame 3, dropped rejected:invariant 1, rejected:out_of_range 2"
    )


def test_a_short_patch_is_counted_acknowledged_and_survived(router, bus_cfg) -> None:  # type: ignore[no-untyped-def]
    hyps = EXAMPLES[messages.Hypotheses]
    body = msgpack.unpackb(codec.encode(hyps)[0], raw=False)
    body["objects"][0]["patch"] = b"\x00" * 7
    ack, health = survives(
        router,
        bus_cfg,
        "recognition",
        "hypotheses",
        [
            (msgpack.packb({**body, "seq": 0}, use_bin_type=True), codec.encode(hyps)[1]),
            codec.encode(dataclasses.replace(hyps, seq=1)),
        ],
    )
    assert ack.dropped == {"rejected:out_of_range": 1}
    assert health.endswith("; last ack: frame 1, dropped rejected:out_of_range 1")
