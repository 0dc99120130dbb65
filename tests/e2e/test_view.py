"""``procmem view`` serves a live pipeline to a client speaking Foxglove's WebSocket protocol.

It runs the README's three-terminal recipe: the pipeline (``procmem up segmentation``, here the
module's launched pipeline on a free port), its ``procmem view`` line and its ``procmem replay``
line, each given the pipeline's endpoint and a free WebSocket port.
"""

from __future__ import annotations

import asyncio
import base64
import json
import shlex
import struct
import subprocess
import threading
from collections.abc import Callable
from typing import Any

import pytest
import websockets
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from procmem.settings import free_port
from tests.conftest import ROOT, procmem_cmd
from tests.e2e.conftest import Pipeline

pytestmark = pytest.mark.slow  # every test here starts processes or runs for seconds

SUBPROTOCOL: Any = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01
WANTED: dict[str, Any] = {"/procmem/default/color": RawImage, "/procmem/default/hypotheses": ImageAnnotations}
REPLAYS = 3
"""Replays of the cue at most: a subscription the server has not applied yet misses a first one."""
TIMEOUT_S = 60.0
README_PORT = "8765"


def live_recipe() -> tuple[list[str], list[str]]:
    """The arguments of the README's ``procmem view`` and ``procmem replay`` lines."""
    readme = (ROOT / "README.md").read_text()
    block = readme.split("In three terminals:\n\n```\n", 1)[1].split("```", 1)[0].splitlines()
    assert block[0] == "procmem up segmentation"
    return shlex.split(block[1])[1:], shlex.split(block[2])[1:]


async def client(port: int, play: Callable[[], None]) -> dict[str, Any]:
    """Subscribe to the colour and hypotheses twins, start the replay, and return the first
    RawImage and the first annotation with boxes, decoded."""
    got: dict[str, Any] = {}
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        channels: dict[int, dict[str, Any]] = {}
        while not set(WANTED) <= {c["topic"] for c in channels.values()}:
            msg = json.loads(await asyncio.wait_for(ws.recv(), TIMEOUT_S))
            if msg["op"] == "advertise":
                channels.update({c["id"]: c for c in msg["channels"]})
        subs = {i: c for i, c in enumerate(c for c in channels.values() if c["topic"] in WANTED)}
        for c in subs.values():
            assert c["encoding"] == "protobuf" and c["schemaEncoding"] == "protobuf"
            assert base64.b64decode(c["schema"])  # the FileDescriptorSet Foxglove decodes with
        await ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in subs.items()],
                }
            )
        )
        done = threading.Event()

        def replays() -> None:
            for _ in range(REPLAYS):
                if not done.is_set():
                    play()

        player = threading.Thread(target=replays)
        player.start()
        try:
            while len(got) < len(WANTED):
                data = await asyncio.wait_for(ws.recv(), TIMEOUT_S)
                if isinstance(data, str) or data[0] != MESSAGE_DATA:
                    continue
                sub, _log_time = struct.unpack_from("<IQ", data, 1)
                topic = subs[sub]["topic"]
                msg = WANTED[topic].FromString(data[13:])
                if topic.endswith("/color") or msg.points:
                    got.setdefault(topic, msg)
        finally:
            done.set()
            await asyncio.get_running_loop().run_in_executor(None, player.join)
    return got


def test_view_serves_the_twins_of_a_live_pipeline(pipeline: Pipeline) -> None:
    port = free_port()
    endpoint = pipeline.cfg.connect[0]
    view_args, replay_args = live_recipe()
    assert view_args == ["view", "--port", README_PORT]
    view_args[2] = str(port)
    proc = subprocess.Popen(
        procmem_cmd(*view_args, "-e", endpoint),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()  # printed once it listens and is subscribed
        assert first == f"serving namespace default to Foxglove on ws://127.0.0.1:{port}\n", proc.stderr

        def play() -> None:
            r = subprocess.run(
                procmem_cmd(*replay_args, "-e", endpoint), cwd=ROOT, capture_output=True, text=True
            )
            assert r.returncode == 0, r.stderr

        got = asyncio.run(client(port, play))
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=30)
    colour, boxes = got["/procmem/default/color"], got["/procmem/default/hypotheses"]
    assert (colour.encoding, colour.width, colour.height) == ("rgb8", 320, 240)
    assert len(colour.data) == 320 * 240 * 3 and colour.timestamp.seconds > 0
    x0, y0 = boxes.points[0].points[0].x, boxes.points[0].points[0].y
    assert 0 <= x0 < 320 and 0 <= y0 < 240 and boxes.points[0].type == boxes.points[0].LINE_LOOP
    assert proc.returncode == 0, err
    assert out.splitlines()[-1].startswith("received ") and "0 messages rejected" in out
