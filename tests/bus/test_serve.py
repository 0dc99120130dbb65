"""``serve``: one message-type policy for every service (the key says the type), and every
process run the same way (``procmem run`` over ``run_service``)."""

from __future__ import annotations

import subprocess
import threading

import pytest

from procmem.bus import Bus, BusConfig, Inbox, serve, wait_for
from procmem.services import PROCESSES, service_class
from procmem.services.voting import VotingService
from procmem.wire import codec, keys, messages
from tests.conftest import Router, procmem_cmd

OBSERVATION = messages.Observation(
    seq=0, stamp_ns=1, frame_id="cam", objects=[], action="idle", action_score=0.0, target=None
)
MARK = messages.DemoControl(seq=0, stamp_ns=1, command="reset", task="t", frame_seq=-1)


@pytest.mark.slow
def test_a_message_of_the_wrong_type_is_rejected_counted_and_the_service_keeps_serving(
    router: Router, bus_cfg: BusConfig
) -> None:
    stop = threading.Event()
    rejections = []
    thread = threading.Thread(target=lambda: rejections.append(serve(VotingService(), bus_cfg, stop)))
    thread.start()
    try:
        with Bus(bus_cfg, "probe") as bus:
            assert wait_for(lambda: "voting" in bus.alive_services(0.5), 10.0)
            acks = Inbox()
            bus.subscribe([keys.ack_key(bus_cfg.namespace, "voting")], acks)
            bus.publish(keys.OBSERVATION, MARK)  # a DemoControl where an Observation belongs
            bus.publish(keys.OBSERVATION, OBSERVATION)
            items = [acks.get(timeout=10.0) for _ in range(2)]  # the bad one's ack, then the good one's
            assert None not in items
            bad, good = (codec.decode(i[1], i[2], expected=messages.Ack) for i in items if i is not None)
            assert (bad.frame_seq, bad.dropped) == (
                -1,
                {"rejected:wrong_type": 1},
            )  # a mark's seq is no frame's
            assert (good.seq, good.frame_seq) == (1, 0)  # the observation was handled, not taken for a repeat
    finally:
        stop.set()
        thread.join(10)
    assert dict(rejections[0].counts) == {"wrong_type": 1}


def test_message_on_gives_each_key_its_type() -> None:
    assert keys.message_on("frame") is messages.Frame
    assert keys.message_on("execution/demo") is messages.DemoControl
    assert keys.message_on("ack/voting") is messages.Ack
    assert keys.message_on("elsewhere") is None


@pytest.mark.parametrize("process", PROCESSES)
@pytest.mark.slow
def test_every_process_is_a_service_run_by_procmem_run(process: str) -> None:
    cls = service_class(process)
    assert cls.name == process
    done = subprocess.run(procmem_cmd("run", process, "--help"), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and f"procmem run {process}" in done.stdout and "--connect" in done.stdout
