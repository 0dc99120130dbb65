"""Where capture gets its frames: the renderer, a recording, a TUM folder or a RealSense camera.

A source is an iterator of ``Item``s: a frame or a demonstration mark, due ``offset_ns`` after the
stream starts (``None``: the device paces itself, publish when it arrives). Producing is lazy
(``item.produce()``), so a frame capture skips because it is late is never rendered or decoded.
Sources give whatever seq and stamp they have; capture renumbers and restamps.

Specs: ``sim:SCENARIO[:SEED]``, ``mcap:FILE``, ``tum:DIR``, ``realsense``.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Protocol

from procmem.adapters.sim import sim_controls, sim_frame
from procmem.errors import ConfigError, ProcmemError
from procmem.wire import codec, keys
from procmem.wire.messages import DemoControl, Frame

DEFAULT_FPS = 30.0
SPECS = "sim:SCENARIO[:SEED] | mcap:FILE | tum:DIR | realsense | none"


class SourceError(ProcmemError):
    """A source cannot be opened: missing package, no device, unreadable input."""


@dataclass(frozen=True, slots=True)
class Item:
    """One thing a source offers, produced only if capture decides to publish it."""

    kind: Literal["frame", "control"]
    offset_ns: int | None
    """When it is due, after the stream's start; None: as soon as the device delivers it."""
    produce: Callable[[], Frame | DemoControl]


class Source(Protocol):
    """What capture reads from."""

    name: str
    dropped: int
    """Frames the source itself lost (a device queue overflowing), reported with capture's own."""

    def items(self) -> Iterator[Item]: ...

    def close(self) -> None: ...


def _period_ns(fps: float) -> int:
    if not fps > 0:
        raise ConfigError("--fps", fps, "must be > 0")
    return round(1e9 / fps)


def _ready(msg: Frame | DemoControl) -> Callable[[], Frame | DemoControl]:
    return lambda: msg


class McapSource:
    """A recording as a camera: its frames and marks at their recorded timing, in log-time order.

    With ``fps`` the frames are re-timed to that rate and each mark is due with the frame before it.
    """

    def __init__(self, path: str, fps: float | None = None) -> None:
        from procmem.recording.reader import open_recording

        self.name = f"mcap:{path}"
        self.dropped = 0
        self._period = None if fps is None else _period_ns(fps)
        self._recording = open_recording(path)
        self._wanted = {keys.FRAME.suffix: "frame", keys.DEMO_CONTROL.suffix: "control"}

    def items(self) -> Iterator[Item]:
        first: int | None = None
        frames = 0
        for rec in self._recording.messages(keys=[f"{keys.ROOT}/*/{s}" for s in self._wanted]):
            kind = self._wanted[rec.key.split("/", 2)[2]]
            if self._period is not None:
                offset = max(frames - (kind == "control"), 0) * self._period
            else:
                first = rec.log_time_ns if first is None else first
                offset = rec.log_time_ns - first
            frames += kind == "frame"
            expected = keys.FRAME.message if kind == "frame" else keys.DEMO_CONTROL.message
            yield Item(kind, offset, _decoder(rec.payload, rec.encoding, expected))  # type: ignore[arg-type]

    def close(self) -> None:
        self._recording.close()


def _decoder(payload: bytes, encoding: str, expected: type[Any]) -> Callable[[], Frame | DemoControl]:
    return lambda: codec.decode(payload, encoding, expected)  # type: ignore[no-any-return]


class SimSource:
    """The renderer, live: frame k of the scenario is rendered when capture publishes it.

    A live camera does not stop, so neither does this source: demonstration after demonstration
    of the scenario, seeds ``SEED``, ``SEED + 1``, ... (each a new person, pace and layout), until
    capture is stopped. A task scenario's demonstration is framed by marks (``start`` before its
    first frame, ``end`` with its last); ``random`` has none. Each one starts one frame period
    after the previous one ends. Frames are 320x240, as ``procmem sim`` renders by default.
    """

    def __init__(self, spec: str, fps: float | None = None) -> None:
        from procmem.core.sim import SCENARIOS, SimConfig, Simulation

        scenario, _, seed = spec.partition(":")
        if scenario not in SCENARIOS:
            raise ConfigError("sim scenario", scenario, f"use one of {', '.join(SCENARIOS)}")
        if seed and not seed.isdigit():
            raise ConfigError("sim seed", seed, "use a non-negative integer")
        self._rate = DEFAULT_FPS if fps is None else fps
        self._period = _period_ns(self._rate)
        self._config = SimConfig(scenario=scenario, seed=int(seed or 0), fps=self._rate)
        self._first = Simulation(self._config)  # opened here, so its cost is not capture's lateness
        self.name = f"sim:{spec}"
        self.dropped = 0

    def _simulation(self, seed: int) -> Any:
        from procmem.core.sim import Simulation

        if seed == self._config.seed:
            return self._first
        return Simulation(dataclasses.replace(self._config, seed=seed))

    def items(self) -> Iterator[Item]:
        base = 0
        for seed in itertools.count(self._config.seed):
            sim = self._simulation(seed)
            last = base + (len(sim) - 1) * self._period
            before, after = sim_controls(sim)
            for mark in before:
                yield Item("control", base, _ready(mark))
            for k in range(len(sim)):
                yield Item("frame", base + k * self._period, functools.partial(self._render, sim, k))
            for mark in after:
                yield Item("control", last, _ready(mark))
            base = last + self._period

    def _render(self, sim: Any, seq: int) -> Frame:
        return sim_frame(sim, seq)[0]

    def close(self) -> None:
        pass


class TumSource:
    """A TUM RGB-D sequence folder (read by ``procmem.recording.importers``) at its recorded timing or ``fps``.

    Intrinsics follow the folder name (``freiburg1``/``2``/``3``; fr2 when it names none).
    """

    def __init__(self, path: str, fps: float | None = None) -> None:
        import re

        self.name = f"tum:{path}"
        self.dropped = 0
        self._folder = Path(path)
        found = re.search(r"freiburg([123])", self._folder.resolve().name)
        self._camera = f"fr{found.group(1)}" if found else "fr2"
        self._period = None if fps is None else _period_ns(fps)
        next(self._frames())  # lists, association and the first images are checked before capture starts

    def _frames(self) -> Iterator[Frame]:
        from procmem.recording.importers import read_tum

        return read_tum(self._folder, self._camera)

    def items(self) -> Iterator[Item]:
        first: int | None = None
        for k, frame in enumerate(self._frames()):
            first = frame.stamp_ns if first is None else first
            offset = frame.stamp_ns - first if self._period is None else k * self._period
            yield Item("frame", offset, _ready(frame))

    def close(self) -> None:
        pass


class RealSenseSource:
    """An Intel RealSense camera through pyrealsense2: colour bgr8 with depth aligned to it."""

    def __init__(self, fps: float | None, width: int = 640, height: int = 480) -> None:
        try:
            import pyrealsense2 as rs  # type: ignore[import-not-found]
        except ImportError:
            raise SourceError(
                "the realsense source needs the pyrealsense2 package: pip install 'procmem[realsense]'"
            ) from None
        self.name = "realsense"
        self.dropped = 0
        if len(rs.context().query_devices()) == 0:
            raise SourceError("no RealSense camera attached")
        rate = round(1e9 / _period_ns(DEFAULT_FPS if fps is None else fps))
        config = rs.config()
        config.enable_stream(rs.stream.color, width, height, rs.format.bgr8, rate)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, rate)
        self._rs, self._pipeline = rs, rs.pipeline()
        try:
            profile = self._pipeline.start(config)
        except RuntimeError as exc:
            raise SourceError(f"cannot start the RealSense camera: {exc}") from None
        self._depth_scale = 1.0 / profile.get_device().first_depth_sensor().get_depth_scale()
        self._align = rs.align(rs.stream.color)
        self._last_number: int | None = None

    def _grab(self) -> Frame:
        import numpy as np

        from procmem.adapters.frames import make_frame

        try:
            frames = self._align.process(self._pipeline.wait_for_frames())
        except RuntimeError as exc:  # librealsense reports a timeout or an unplugged camera this way
            raise SourceError(f"RealSense camera: {exc}") from None
        color, depth = frames.get_color_frame(), frames.get_depth_frame()
        number = int(frames.get_frame_number())
        if self._last_number is not None and number > self._last_number + 1:
            self.dropped += number - self._last_number - 1
        self._last_number = number
        intr = color.get_profile().as_video_stream_profile().get_intrinsics()
        return make_frame(
            seq=0,
            stamp_ns=0,
            bgr=np.asanyarray(color.get_data()),
            depth=np.asanyarray(depth.get_data()),
            depth_scale=self._depth_scale,
            fx=intr.fx,
            fy=intr.fy,
            cx=intr.ppx,
            cy=intr.ppy,
            frame_id="realsense_color",
        )

    def items(self) -> Iterator[Item]:
        while True:
            yield Item("frame", None, self._grab)

    def close(self) -> None:
        self._pipeline.stop()


class StandbySource:
    """``none``: no camera attached yet; capture holds its token and publishes nothing until stopped.

    What ``procmem demo`` runs, while lockstep replay plays the camera's part.
    """

    name = "none"
    dropped = 0

    def items(self) -> Iterator[Item]:
        return iter(())

    def close(self) -> None:
        pass


def open_source(spec: str, fps: float | None = None) -> Source:
    """Parse a ``--source`` spec and open it (ConfigError for a bad spec, SourceError if unavailable)."""
    kind, _, rest = spec.partition(":")
    if kind == "mcap" and rest:
        return McapSource(rest, fps)
    if kind == "tum" and rest:
        return TumSource(rest, fps)
    if kind == "sim" and rest:
        return SimSource(rest, fps)
    if kind == "realsense" and not rest:
        return RealSenseSource(fps)
    if kind == "none" and not rest:
        return StandbySource()
    raise ConfigError("--source", spec, f"use {SPECS}")
