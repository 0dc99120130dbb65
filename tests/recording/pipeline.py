"""Test helpers: synthetic recordings and a small echo/ack service run by the real ``serve`` loop."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from procmem.adapters.frames import make_frame
from procmem.bus import Bus, BusConfig, Rejections, serve, wait_for
from procmem.recording.writer import RecordingWriter
from procmem.services.service import Service
from procmem.wire import messages as m

NS = "default"
T0 = 1_700_000_000_000_000_000


def frame(seq: int, stamp_ns: int, size: tuple[int, int] = (8, 6), seed: int = 0) -> m.Frame:
    rng = np.random.default_rng(seed + seq)
    w, h = size
    bgr = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    depth = rng.integers(400, 4000, (h, w), dtype=np.uint16)
    return make_frame(
        seq=seq, stamp_ns=stamp_ns, bgr=bgr, depth=depth, depth_scale=1000.0, fx=5.0, fy=5.0, cx=4.0, cy=3.0
    )


def demo_messages(
    n_frames: int, period_ns: int = 10_000_000, task: str = "water-flower"
) -> list[tuple[str, Any, int]]:
    """(key, message, log time): a start mark, frames with a mid-stream end/start pair, an end mark."""
    out: list[tuple[str, Any, int]] = []
    control = f"procmem/{NS}/demo/control"
    out.append((control, m.DemoControl(seq=0, stamp_ns=T0, command="start", task=task, frame_seq=-1), T0))
    for i in range(n_frames):
        t = T0 + (i + 1) * period_ns
        out.append((f"procmem/{NS}/frame", frame(i, t), t))
        if i == n_frames // 2:
            out.append((control, m.DemoControl(seq=1, stamp_ns=t, command="end", task=task, frame_seq=i), t))
            out.append(
                (control, m.DemoControl(seq=2, stamp_ns=t, command="start", task=task, frame_seq=i), t)
            )
    t = T0 + (n_frames + 1) * period_ns
    out.append(
        (control, m.DemoControl(seq=3, stamp_ns=t, command="end", task=task, frame_seq=n_frames - 1), t)
    )
    return out


def write_recording(path: Path, items: list[tuple[str, Any, int]], chunk_size: int = 64 * 1024) -> Path:
    with RecordingWriter(path, chunk_size=chunk_size) as w:
        for key, msg, t in items:
            w.write_message(key, msg, log_time_ns=t)
    return path


class Echo(Service):
    """Acks every frame (watermark = its seq) and counts the stream's marks, like a pipeline's last stage.

    With ``ack_until`` it stops acknowledging frames after that seq, as a stage that died would.
    One subscription covers both keys: Zenoh runs each subscription's callbacks on its own
    thread, so only one subscription keeps frames and marks in publication order.
    """

    name = "echo"
    inputs = ("**",)
    taken = ("frame", "demo/control")
    outputs = ()

    def __init__(self, ack_until: int | None = None) -> None:
        self.received: list[tuple[str, int]] = []
        self.ack_until = ack_until
        self.controls = 0
        self.watermark = -1

    def handle(self, key: str, msg: Any) -> list[Any]:
        if key not in self.taken:
            return []
        if isinstance(msg, m.DemoControl):
            if msg.frame_seq == -1:  # a new stream: its counts start afresh, as the pipeline's do
                self.watermark, self.controls = -1, 0
            self.controls += 1
        self.received.append((key, msg.seq))
        return []

    def ack(self, key: str, msg: Any) -> m.Ack | None:
        if key not in self.taken:
            return None
        if isinstance(msg, m.Frame):
            if self.ack_until is not None and msg.seq > self.ack_until:
                return None
            self.watermark = msg.seq
        return self.make_ack(frame_seq=self.watermark, controls=self.controls)


@contextmanager
def served(service: Service, cfg: BusConfig) -> Iterator[list[Rejections]]:
    """Run ``service`` with the real ``bus.serve`` loop in a thread until the block ends."""
    stop = threading.Event()
    result: list[Rejections] = []
    thread = threading.Thread(target=lambda: result.append(serve(service, cfg, stop)), daemon=True)
    thread.start()
    try:
        with Bus(cfg, "probe") as bus:
            assert wait_for(lambda: service.name in bus.alive_services(0.5), 10.0), (
                f"{service.name} never came up"
            )
        yield result
    finally:
        stop.set()
        thread.join(10)
