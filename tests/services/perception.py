"""Shared by the perception service tests: frames of the known scene, a small trained model, and
a helper that runs a service process over the real bus and collects what it publishes."""

from __future__ import annotations

import dataclasses
import subprocess
import time
from typing import Any

import numpy as np

from procmem import codec, keys, messages
from procmem.bus import Bus, BusConfig, wait_for
from procmem.core.actions import EXTRA
from procmem.core.classifiers import LinearOvR
from procmem.core.descriptors import sift_at_centre
from procmem.core.recognizer import PerceptionModel
from procmem.frames import make_frame
from tests.conftest import procmem_cmd
from tests.core.scenes import QVGA, table_scene
from tests.validate import validate_payload


def scene_frame(seq: int, shift: int = 0, seed: int = 0) -> messages.Frame:
    """The known table scene with the whole depth image and colour rolled ``shift`` px right."""
    bgr, depth, _ = table_scene(seed)
    return make_frame(
        seq=seq,
        stamp_ns=1_000_000_000 + seq * 33_333_333,
        bgr=np.roll(bgr, shift, axis=1),
        depth=np.roll((depth * 1000).astype(np.uint16), shift, axis=1),
        depth_scale=1000.0,
        fx=QVGA.fx,
        fy=QVGA.fy,
        cx=QVGA.cx,
        cy=QVGA.cy,
    )


def blank_frame(seq: int) -> messages.Frame:
    f = scene_frame(seq)
    return dataclasses.replace(f, depth=bytes(len(f.depth)))


def tiny_model() -> PerceptionModel:
    """Objects: the scene's green-left vs red-right box patches (with noise); actions: two classes
    told apart by the first kinematic feature (speed)."""
    rng = np.random.default_rng(0)
    bgr, _, boxes = table_scene()
    grey = bgr.mean(axis=2)
    import cv2

    def patch(name: str) -> np.ndarray:
        x, y, w, h = boxes[name]
        return cv2.resize(grey[y : y + h, x : x + w].astype(np.uint8), (32, 32), interpolation=cv2.INTER_AREA)

    patches = [
        np.clip(patch(n) + rng.normal(0, 4, (32, 32)), 0, 255).astype(np.uint8)
        for n in ("left", "right") * 20
    ]
    objects = LinearOvR().fit(sift_at_centre(np.stack(patches)), np.array(["left", "right"] * 20))
    n_act = 128 + EXTRA + 2
    X = rng.normal(0, 1, (80, n_act))
    y = np.where(X[:, 128] > 0, "move", "idle")
    actions = LinearOvR().fit(X, y)
    return PerceptionModel(objects=objects, actions=actions)


def _round_trip(bus: Bus, key: str) -> None:
    """A get on ``key``: once it is answered, our earlier subscriptions have reached the router."""
    for _ in bus._session().get(key, timeout=5.0):
        pass


def run_over_bus(
    bus_cfg: BusConfig,
    router_endpoint: str,
    service: str,
    extra: list[str],
    inputs: list[tuple[str, Any]],
    out: str,
) -> tuple[list[Any], list[messages.Ack], str, int]:
    """Run ``procmem run SERVICE`` against the router, publish ``inputs`` (plus one garbage
    payload first), and collect the decoded outputs on ``out`` and the acks, validating each.

    Both services publish exactly one output and one ack per valid input; outputs and acks come
    through separate subscriptions, so their relative arrival order is not guaranteed."""
    proc = subprocess.Popen(
        procmem_cmd("run", service, "-e", router_endpoint, "--namespace", bus_cfg.namespace, *extra),
        stderr=subprocess.PIPE,
        text=True,
    )
    got: list[Any] = []
    acks: list[messages.Ack] = []
    try:
        with Bus(bus_cfg, f"test-{service}") as bus:
            assert wait_for(lambda: service in bus.alive_services(0.5), 30)
            from procmem.bus import Inbox

            inbox = Inbox()
            ack_key = keys.ack_key(bus_cfg.namespace, service)
            bus.subscribe([bus.key(out), ack_key], inbox)
            _round_trip(bus, ack_key)
            bus.put(bus.key(inputs[0][0]), b"\x00garbage", codec.encode(inputs[0][1])[1])
            for key, msg in inputs:
                bus.publish_to(bus.key(key), msg)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and min(len(acks), len(got)) < len(inputs):
                item = inbox.get(timeout=0.2)
                if item is None:
                    continue
                validate_payload(item[1])
                (acks if item[0] == ack_key else got).append(codec.decode(item[1]))
            time.sleep(0.3)  # anything extra (a duplicate) would arrive now
            while (item := inbox.get(timeout=0.1)) is not None:
                (acks if item[0] == ack_key else got).append(codec.decode(item[1]))
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=15)
    return got, acks, err, proc.returncode
