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
from procmem.core.sim.objects import CATALOG, LEVER, LEVER_TRAVEL, SKIN_TONES
from procmem.core.sim.render import Instance, Raster, Renderer
from procmem.core.sim.scenario import SCENARIOS, perform_random, perform_task, random_scene, task_scene
from procmem.core.sim.script import Script, Step
from procmem.core.tasks import TASKS

EPOCH_NS = 1_767_225_600_000_000_000
"""Stamp of frame 0 (2026-01-01T00:00:00Z): stamps never depend on the wall clock."""
FRAME_ID = "sim_camera"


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


class Simulation:
    """Builds the scene and the whole script up front; renders frames on demand."""

    def __init__(self, cfg: SimConfig) -> None:
        if cfg.scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {cfg.scenario!r}; known: {', '.join(SCENARIOS)}")
        self.cfg = cfg
        rng = np.random.default_rng([cfg.seed, zlib.crc32(cfg.scenario.encode())])
        pitch = rng.uniform(30.0, 50.0)
        distance = rng.uniform(0.8, min(1.3, 1.38 - 0.25 * np.cos(np.radians(pitch))))
        self.camera = Camera.carmine(cfg.width, cfg.height, distance, pitch, rng.uniform(-8.0, 8.0))
        light = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.6, -0.1), 1.0])
        self.renderer = Renderer(self.camera, light, ambient=rng.uniform(0.4, 0.5))
        from procmem.core.sim.sensor import Sensor

        self.sensor = Sensor(
            cfg.width,
            cfg.height,
            self.camera.fx,
            cfg.seed,
            cfg.noise,
            cfg.colour_noise,
            gain=rng.uniform(0.85, 1.15),
            offset=rng.uniform(-0.03, 0.03),
            tint=tuple(rng.uniform(0.96, 1.04, 3)),  # type: ignore[arg-type]
        )
        tone = rng.uniform(0, len(SKIN_TONES) - 1)
        lo = int(min(tone, len(SKIN_TONES) - 2))
        skin = tuple(
            (1 - (tone - lo)) * np.array(SKIN_TONES[lo]) + (tone - lo) * np.array(SKIN_TONES[lo + 1])
        )
        shoulder = np.array([rng.uniform(0.45, 0.55), rng.uniform(-0.4, -0.3), rng.uniform(0.45, 0.55)])
        self.arm = Arm(rng.uniform(0.88, 1.12), skin, shoulder)  # type: ignore[arg-type]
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

    def __len__(self) -> int:
        return len(self.script.steps)

    def stamp_ns(self, seq: int) -> int:
        return EPOCH_NS + round(seq * 1e9 / self.cfg.fps)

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
