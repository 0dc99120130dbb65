"""A training set rendered from seeds: which renders, and how each one's conditions are drawn.

The bundled model is trained on what the renderer makes from a small JSON config committed with
it (``models/perception-train.json``), not on recordings: the recordings budget no longer bounds
the variety, and the same config rebuilds the same model byte for byte. Each render's frame rate,
distractors, frame drops, stamp jitter, sensor noise, demonstrator (hand size, skin tone),
lighting, table colour and camera pose are drawn from its seed, within the config's ranges.

Config (JSON)::

    {"renders": [{"scenario": "random", "seeds": [10000, 10039], "executions": 8},
                 {"scenario": "tasks", "seeds": [11000, 11011]}],
     "vary": {"fps": [5, 60], "distractors": [0, 3], ...},
     "sample_hz": 15,
     "classifiers": {"object_c": 0.1, "action_trees": 100, "action_leaves": 1000}}

``"tasks"`` stands for each of the four tasks; ``seeds`` are inclusive; every ``vary`` entry is a
[low, high] range except ``table`` (a list of albedos to choose from) and ``drop`` ([share of
renders with drops, highest drop probability]).
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from procmem.core.sim import SCENARIOS, SimConfig
from procmem.core.sim.simulation import reach
from procmem.core.tasks import TASKS
from procmem.errors import ConfigError

VARY_STREAM = 3
"""Extra word of the seed of a render's condition draws (the scene and script use their own)."""
RANGES = {
    "fps": (5.0, 60.0),
    "distractors": (0, 3),
    "noise": (0.0, 2.0),
    "colour_noise": (0.0, 2.0),
    "jitter": (0.0, 0.008),
    "hand_scale": (0.5, 1.5),
    "skin_tone": (0.0, 3.0),
    "brightness": (0.3, 2.0),
    "camera_height": (0.25, 1.2),
    "camera_pitch": (20.0, 70.0),
}
"""What each ``vary`` range may span (the renderer's limits)."""
CLASSIFIER_KEYS = ("object_c", "action_trees", "action_leaves")


@dataclass(frozen=True)
class RenderSet:
    """One line of the config: a scenario (or all four tasks) over a seed range."""

    scenario: str
    first: int
    last: int
    executions: int | None = None


@dataclass(frozen=True)
class TrainingConfig:
    """The renders of a training set and the ranges their conditions are drawn from."""

    renders: tuple[RenderSet, ...]
    vary: dict[str, Any] = field(default_factory=dict)
    sample_hz: float | None = None
    """Frames per second of each render that become samples (None: every frame): a 60 frames/s
    render then weighs as much as a 10 frames/s one of the same length."""
    classifiers: dict[str, Any] = field(default_factory=dict)
    """``object_c``, ``action_trees``, ``action_leaves`` (``procmem.workflows.training``'s
    defaults where absent)."""

    def train_params(self) -> dict[str, Any]:
        """Keyword arguments of ``procmem.workflows.training.train``."""
        return {**self.classifiers, "sample_hz": self.sample_hz}

    @classmethod
    def from_json(cls, text: str, origin: str = "config") -> TrainingConfig:
        """Parse and check a config; ConfigError naming what is wrong."""
        try:
            raw = json.loads(text)
            renders = tuple(
                RenderSet(str(r["scenario"]), int(r["seeds"][0]), int(r["seeds"][1]), r.get("executions"))
                for r in raw["renders"]
            )
            hz = raw.get("sample_hz")
            classifiers = {
                k: raw["classifiers"][k] for k in CLASSIFIER_KEYS if k in raw.get("classifiers", {})
            }
            cfg = cls(renders, dict(raw.get("vary", {})), None if hz is None else float(hz), classifiers)
        except (ValueError, KeyError, TypeError, IndexError) as exc:
            raise ConfigError(origin, type(exc).__name__, f"not a training config ({exc})") from None
        cfg.check(origin)
        return cfg

    def check(self, origin: str = "config") -> None:
        for r in self.renders:
            if r.scenario not in (*SCENARIOS, "tasks") or r.first > r.last:
                raise ConfigError(origin, r.scenario, "renders need a known scenario and seeds [first, last]")
        for key, value in self.vary.items():
            if key == "table":
                ok = all(len(c) == 3 and all(0 <= v <= 1 for v in c) for c in value) and value
            elif key == "drop":
                ok = len(value) == 2 and 0 <= value[0] <= 1 and 0 <= value[1] < 1
            else:
                lo, hi = RANGES.get(key, (1.0, 0.0))
                ok = len(value) == 2 and lo <= value[0] <= value[1] <= hi
            if not ok:
                raise ConfigError(origin, key, f"vary.{key} {value!r} is outside what the renderer can show")
        if self.sample_hz is not None and not self.sample_hz > 0:
            raise ConfigError(origin, self.sample_hz, "sample_hz must be positive")

    def sim_configs(self) -> Iterator[SimConfig]:
        """Every render of the set, its conditions drawn from its seed (deterministic)."""
        for r in self.renders:
            for scenario in TASKS if r.scenario == "tasks" else (r.scenario,):
                for seed in range(r.first, r.last + 1):
                    yield self.draw(scenario, seed, r.executions)

    def draw(self, scenario: str, seed: int, executions: int | None = None) -> SimConfig:
        """One render's conditions: each ``vary`` entry drawn from ``[seed, scenario]``."""
        rng = np.random.default_rng([seed, zlib.crc32(scenario.encode()), VARY_STREAM])
        v = self.vary

        def uniform(key: str) -> float | None:
            return float(rng.uniform(*v[key])) if key in v else None

        def level(key: str) -> float:
            return float(rng.uniform(*v[key])) if key in v else 1.0

        fps = float(np.exp(rng.uniform(*np.log(v["fps"])))) if "fps" in v else 30.0
        fps = round(fps * 2) / 2
        distractors = (
            int(rng.integers(v["distractors"][0], v["distractors"][1] + 1)) if "distractors" in v else 0
        )
        drop = 0.0
        if "drop" in v and rng.random() < v["drop"][0]:
            drop = float(rng.uniform(0.0, v["drop"][1]))
        jitter = uniform("jitter") or 0.0
        table = None
        if "table" in v:
            table = tuple(float(c) for c in v["table"][int(rng.integers(len(v["table"])))])
        pitch = uniform("camera_pitch")
        height = uniform("camera_height")
        if height is not None:
            at = pitch if pitch is not None else 40.0
            height = min(height, 0.98 * reach(at) * float(np.sin(np.radians(at))))
            pitch = at
        return SimConfig(
            scenario,
            seed,
            fps=fps,
            distractors=distractors,
            noise=level("noise"),
            colour_noise=level("colour_noise"),
            executions=executions,
            drop=drop,
            jitter=min(jitter, 0.45 / fps),
            hand_scale=uniform("hand_scale"),
            skin_tone=uniform("skin_tone"),
            brightness=uniform("brightness"),
            table=table,  # type: ignore[arg-type]
            camera_height=height,
            camera_pitch=pitch,
        )
