"""One rendered recording: seeded scene, camera, demonstrator and sensor; images on demand.

Everything random comes from ``np.random.default_rng([seed, scenario])`` (scene and script) and
``[seed, frame]`` (sensor flicker), so the same arguments give the same arrays in any process.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from procmem.core.sim.arm import Arm
from procmem.core.sim.camera import Camera
from procmem.core.sim.objects import CATALOG, LEVER, LEVER_TRAVEL, SKIN_TONES, TABLE, Material
from procmem.core.sim.render import Instance, Raster, Renderer
from procmem.core.sim.scenario import SCENARIOS, perform_random, perform_task, random_scene, task_scene
from procmem.core.sim.script import Script, Step
from procmem.core.tasks import TASKS

EPOCH_NS = 1_767_225_600_000_000_000
"""Stamp of frame 0 (2026-01-01T00:00:00Z): stamps never depend on the wall clock."""
FRAME_ID = "sim_camera"
DROP_STREAM, JITTER_STREAM = 1, 2
"""Extra words of the seed of the frame-drop and stamp-jitter generators."""
RANGE_M = 1.38
"""Farthest camera-to-look-at distance, less a quarter metre times cos(pitch), that keeps the far
objects inside the sensor's 1.4 m range."""


def reach(pitch_deg: float) -> float:
    """The largest camera distance (m) to the look-at point at this pitch."""
    return float(RANGE_M - 0.25 * np.cos(np.radians(pitch_deg)))


def table_material(albedo: tuple[float, float, float]) -> Material:
    """A checkered table top of the given albedo, its second square 6 % darker (the standard
    table's contrast)."""
    a = tuple(float(c) for c in albedo)
    return Material("checker", a, tuple(0.94 * c for c in a), 0.05)  # type: ignore[arg-type]


@dataclass(frozen=True)
class SimConfig:
    """The arguments of one recording."""

    scenario: str
    seed: int = 0
    width: int = 320
    height: int = 240
    fps: float = 30.0
    distractors: int = 0
    noise: float = 1.0
    colour_noise: float = 1.0
    executions: int | None = None
    """tasks: render only the first N executions (a cue); random: how many executions (default 24)"""
    cue: bool = False
    """Mark the recording as a cue (``reset``) even when it covers the whole task (a cue of every
    execution must be recognised, not learned as one more demonstration)."""
    drop: float = 0.0
    """Probability that a frame is dropped (never published: its seq and stamp are missing)."""
    jitter: float = 0.0
    """Capture stamps deviate from seq / fps by up to this many seconds (uniform, below half a
    frame period so they stay in order)."""
    hand_scale: float | None = None
    """Size of the demonstrator's hand and arm (1 = average); None: drawn from the seed (0.88-1.12)."""
    skin_tone: float | None = None
    """0 (lightest) to 3 (darkest) along ``SKIN_TONES``; None: drawn from the seed."""
    brightness: float | None = None
    """Gain of the lighting (1 = average); None: drawn from the seed (0.85-1.15)."""
    table: tuple[float, float, float] | None = None
    """Albedo (linear RGB in [0, 1]) of the table's checker; None: the standard grey."""
    camera_height: float | None = None
    """Height (m) of the camera above the table top; None: drawn from the seed (0.4-1.0)."""
    camera_pitch: float | None = None
    """Degrees the camera looks down; None: drawn from the seed (30-50)."""

    def validate(self) -> None:
        """ValueError naming the first setting outside what the renderer can show."""
        checks = (
            (
                self.scenario in SCENARIOS,
                f"unknown scenario {self.scenario!r}; known: {', '.join(SCENARIOS)}",
            ),
            (self.fps > 0, f"fps {self.fps} must be positive"),
            (self.distractors >= 0, f"distractors {self.distractors} must be >= 0"),
            (self.executions is None or self.executions >= 1, f"executions {self.executions} must be >= 1"),
            (self.noise >= 0 and self.colour_noise >= 0, "noise levels must be >= 0"),
            (0 <= self.drop < 1, f"drop {self.drop} must be in [0, 1)"),
            (
                0 <= self.jitter * max(self.fps, 0.0) < 0.5,
                f"jitter {self.jitter} s must be below half a frame period",
            ),
            (self.hand_scale is None or 0.5 <= self.hand_scale <= 1.5, "hand scale must be in 0.5-1.5"),
            (
                self.skin_tone is None or 0 <= self.skin_tone <= len(SKIN_TONES) - 1,
                "skin tone must be in 0-3",
            ),
            (self.brightness is None or 0.3 <= self.brightness <= 2.0, "brightness must be in 0.3-2"),
            (self.table is None or all(0 <= c <= 1 for c in self.table), "table colour must be in [0, 1]"),
            (
                self.camera_pitch is None or 20 <= self.camera_pitch <= 70,
                "camera pitch must be 20-70 degrees",
            ),
            (
                self.camera_height is None or 0.25 <= self.camera_height <= 1.2,
                "camera height must be 0.25-1.2 m",
            ),
        )
        for ok, reason in checks:
            if not ok:
                raise ValueError(reason)


class Simulation:
    """Builds the scene and the whole script up front; renders frames on demand."""

    def __init__(self, cfg: SimConfig) -> None:
        cfg.validate()
        self.cfg = cfg
        crc = zlib.crc32(cfg.scenario.encode())
        rng = np.random.default_rng([cfg.seed, crc])
        pitch = rng.uniform(30.0, 50.0)
        distance = rng.uniform(0.8, min(1.3, reach(pitch)))
        yaw = rng.uniform(-8.0, 8.0)
        if cfg.camera_pitch is not None or cfg.camera_height is not None:
            height = distance * np.sin(np.radians(pitch)) if cfg.camera_height is None else cfg.camera_height
            pitch = pitch if cfg.camera_pitch is None else cfg.camera_pitch
            distance = height / np.sin(np.radians(pitch))
            if distance > reach(pitch):
                raise ValueError(
                    f"a camera {height:.2f} m high looking down {pitch:.0f} degrees puts the table "
                    f"beyond the sensor's range (at most {reach(pitch) * np.sin(np.radians(pitch)):.2f} m high)"
                )
        self.camera = Camera.carmine(cfg.width, cfg.height, distance, pitch, yaw)
        light = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.6, -0.1), 1.0])
        table = TABLE if cfg.table is None else table_material(cfg.table)
        self.renderer = Renderer(self.camera, light, ambient=rng.uniform(0.4, 0.5), table=table)
        from procmem.core.sim.sensor import Sensor

        gain, offset = rng.uniform(0.85, 1.15), rng.uniform(-0.03, 0.03)
        self.sensor = Sensor(
            cfg.width,
            cfg.height,
            self.camera.fx,
            cfg.seed,
            cfg.noise,
            cfg.colour_noise,
            gain=gain if cfg.brightness is None else cfg.brightness,
            offset=offset,
            tint=tuple(rng.uniform(0.96, 1.04, 3)),  # type: ignore[arg-type]
        )
        tone = rng.uniform(0, len(SKIN_TONES) - 1)
        tone = tone if cfg.skin_tone is None else cfg.skin_tone
        lo = int(min(tone, len(SKIN_TONES) - 2))
        skin = tuple(
            (1 - (tone - lo)) * np.array(SKIN_TONES[lo]) + (tone - lo) * np.array(SKIN_TONES[lo + 1])
        )
        shoulder = np.array([rng.uniform(0.45, 0.55), rng.uniform(-0.4, -0.3), rng.uniform(0.45, 0.55)])
        scale = rng.uniform(0.88, 1.12)
        self.arm = Arm(scale if cfg.hand_scale is None else cfg.hand_scale, skin, shoulder)  # type: ignore[arg-type]
        rest = np.array([rng.uniform(0.36, 0.44), rng.uniform(-0.22, -0.12), rng.uniform(0.1, 0.16)])
        if cfg.scenario == "random":
            objects = random_scene(rng, cfg.distractors)
            self.script = Script(objects, self.arm, rest, cfg.fps, rng)
            perform_random(self.script, rng, cfg.executions or 24)
            self.task: str | None = None
        else:
            objects, dest = task_scene(cfg.scenario, rng, cfg.distractors)
            self.script = Script(objects, self.arm, rest, cfg.fps, rng)
            n = (
                len(TASKS[cfg.scenario])
                if cfg.executions is None
                else min(cfg.executions, len(TASKS[cfg.scenario]))
            )
            perform_task(self.script, cfg.scenario, dest, n)
            self.task = cfg.scenario
        self.names = list(objects)
        self._parts = {n: [(p, _part_rot(p.tilt_y_deg)) for p in CATALOG[n].parts] for n in self.names}
        # drops and jitter from streams of their own, so they leave the scene and the script alone
        n = len(self.script.steps)
        drops = np.random.default_rng([cfg.seed, crc, DROP_STREAM]).random(n) < cfg.drop
        self.kept = [seq for seq in range(n) if not drops[seq]] or [0]
        """Seq numbers of the frames published (all of them unless ``drop``)."""
        self._jitter = (
            np.random.default_rng([cfg.seed, crc, JITTER_STREAM]).uniform(-1.0, 1.0, n) * cfg.jitter
        )

    def __len__(self) -> int:
        return len(self.script.steps)

    def stamp_ns(self, seq: int) -> int:
        return EPOCH_NS + round(seq * 1e9 / self.cfg.fps + self._jitter[seq] * 1e9)

    def instances(self, step: Step) -> tuple[list[Instance], list[Instance]]:
        """(primitives of the objects at rest, primitives of the held object and the arm)."""
        still: list[Instance] = []
        moving: list[Instance] = []
        for ident, name in enumerate(self.names, start=1):
            pos, rot = step.poses[name]
            out = moving if name == step.held else still
            for part, prot in self._parts[name]:
                size = np.asarray(part.size, np.float32)
                out.append(
                    Instance(
                        ident, part.kind, size, rot @ prot, pos + rot @ np.asarray(part.offset), part.material
                    )
                )
            if name == "toaster":
                off = np.asarray(LEVER.offset) - np.array([0.0, 0.0, LEVER_TRAVEL * step.lever])
                size = np.asarray(LEVER.size, np.float32)
                out.append(Instance(ident, LEVER.kind, size, rot, pos + rot @ off, LEVER.material))
        moving.extend(self.arm.instances(step.hand_pos, step.hand_rot, step.closure))
        return still, moving

    def raster(self, seq: int) -> Raster:
        return self.renderer.render(*self.instances(self.script.steps[seq]))

    def images(self, seq: int) -> tuple[np.ndarray, np.ndarray, Raster]:
        """(BGR uint8, depth uint16 mm, the ideal raster) of frame ``seq``."""
        r = self.raster(seq)
        return self.sensor.colour_bgr(r.rgb, seq), self.sensor.depth_mm(r.z, r.cos, seq), r


def _part_rot(tilt_y_deg: float) -> np.ndarray:
    t = np.radians(tilt_y_deg)
    return np.array([[np.cos(t), 0.0, np.sin(t)], [0.0, 1.0, 0.0], [-np.sin(t), 0.0, np.cos(t)]])
