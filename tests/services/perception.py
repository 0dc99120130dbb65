"""Shared by the perception service tests: frames of the known scene, a small trained model, and
a helper that runs a service process over the real bus and collects what it publishes."""

from __future__ import annotations

import dataclasses
import subprocess
from typing import Any

import numpy as np

from procmem.bus import Bus, BusConfig, wait_for
from procmem.core.classifiers import Forest, LinearOvR
from procmem.core.recognizer import PerceptionModel, action_dim, object_features
from procmem.wire import codec, keys, messages
from tests.conftest import procmem_cmd, round_trip
from tests.core.scenes import qvga_frame, table_scene
from tests.validate import validate_payload


def scene_frame(seq: int, shift: int = 0, seed: int = 0) -> messages.Frame:
    """The known table scene with the whole depth image and colour rolled ``shift`` px right."""
    bgr, depth, _ = table_scene(seed)
    stamp = 1_000_000_000 + seq * 33_333_333
    return qvga_frame(seq, np.roll(bgr, shift, axis=1), np.roll(depth * 1000, shift, axis=1), stamp)


def blank_frame(seq: int) -> messages.Frame:
    f = scene_frame(seq)
    return dataclasses.replace(f, depth=bytes(len(f.depth)))


def tiny_model() -> PerceptionModel:
    """Objects: the scene's left (green) and right (red) boxes, from segmented shifted copies of
    the scene; actions: two classes told apart by the first kinematic feature (speed)."""
    from procmem.adapters.hypotheses import core_hypotheses, segment_frame

    feats, labels = [], []
    for shift in range(-6, 7, 2):
        hyps = core_hypotheses(segment_frame(scene_frame(0, shift=shift))[0])
        feats.append(object_features(hyps.objects, hyps.width))
        labels += ["left" if h.box[0] < 130 else "right" for h in hyps.objects]
    objects = LinearOvR().fit(np.vstack(feats), np.array(labels))
    rng = np.random.default_rng(0)
    X = rng.normal(0, 1, (80, action_dim(2)))
    y = np.where(X[:, 0] > 0, "move", "idle")
    return PerceptionModel(objects=objects, actions=Forest(n_estimators=5).fit(X, y))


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

    Both services publish exactly one output and then one ack per valid input, and samples reach
    the inbox in publication order: once the last input's ack is in, so is every output (a
    duplicate included)."""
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
            round_trip(bus, ack_key)
            bus.put(bus.key(inputs[0][0]), b"\x00garbage", codec.encode(inputs[0][1])[1])
            for key, msg in inputs:
                bus.publish_to(bus.key(key), msg)
            while len(acks) < len(inputs) and (item := inbox.get(timeout=60)) is not None:
                validate_payload(item[1])
                (acks if item[0] == ack_key else got).append(codec.decode(item[1]))
            while (item := inbox.get(timeout=0.0)) is not None:  # anything already in, after the last ack
                (acks if item[0] == ack_key else got).append(codec.decode(item[1]))
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=15)
    return got, acks, err, proc.returncode


def assert_start_up_error(service: str, flag: str, missing: str) -> None:
    """``procmem run SERVICE FLAG MISSING`` exits 2 with one error line, before any bus traffic."""
    done = subprocess.run(
        procmem_cmd("run", service, flag, missing, "-e", "tcp/127.0.0.1:1"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1] == f"procmem: error: model file {missing} does not exist"
