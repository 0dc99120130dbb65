"""Scripted demonstrations: the hand's trajectory, frame by frame, with the action it performs.

Each action has its own motion, so a classifier that sees the hand blob, its displacement and
the carried object's tilt can tell them apart: ``grasp`` approaches slowly along a curve and
closes the fingers; ``move`` lifts and carries the object sideways; ``tilt`` rotates the carried
object towards the target about a horizontal axis and back, the hand staying in place; ``put_down`` descends to the support
and releases; ``push_down`` presses the toaster lever down. Between executions the hand rests
(holding still) or retracts, labelled idle, so boundaries show in the stream.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from procmem.core.sim.arm import UP, Arm, hand_rotation, rotation_about
from procmem.core.sim.objects import LEVER, LEVER_TRAVEL, ObjectSpec
from procmem.core.tasks import IDLE

BASE_SECONDS = {
    "grasp": 1.2,
    "move": 1.0,
    "tilt": 1.1,
    "put_down": 0.9,
    "push_down": 0.8,
    IDLE: 0.3,
    "reach": 0.5,
}
"""Mean durations; each execution's is scaled by a random factor in [0.85, 1.2]. ``reach`` is the
idle transport of the open hand to just before the object a grasp starts from."""


def minjerk(s: float) -> float:
    return float(s * s * s * (10 - 15 * s + 6 * s * s))


@dataclass
class Placed:
    """An object in the scene: its class and its base pose in the world."""

    spec: ObjectSpec
    pos: np.ndarray
    rot: np.ndarray


@dataclass(frozen=True)
class Step:
    """Everything that changes between frames."""

    hand_pos: np.ndarray
    hand_rot: np.ndarray
    closure: float
    poses: dict[str, tuple[np.ndarray, np.ndarray]]
    lever: float
    held: str | None
    action: str
    object: str | None
    execution: int


def grip_radius(spec: ObjectSpec) -> float:
    part = spec.parts[0]
    return float(part.size[1] if part.kind == "box" else part.size[0])


class Script:
    """Builds the list of Steps of one recording by performing executions in order."""

    def __init__(
        self, objects: dict[str, Placed], arm: Arm, rest: np.ndarray, fps: float, rng: np.random.Generator
    ):
        self.objects, self.arm, self.rest_pos, self.fps, self.rng = objects, arm, rest, fps, rng
        self.hand_pos = rest.copy()
        self.hand_rot = hand_rotation(np.array([-1.0, 0.4, 0.0]))
        self.closure = 0.0
        self.lever = 0.0
        self.held: str | None = None
        self._rel: tuple[np.ndarray, np.ndarray] | None = None
        self.steps: list[Step] = []

    # -- bookkeeping -------------------------------------------------------------------------
    def _frames(self, timing: str) -> int:
        """Frames of one segment: its duration in seconds at the frame rate (at least one)."""
        return max(1, round(BASE_SECONDS[timing] * self.rng.uniform(0.85, 1.2) * self.fps))

    def _segment(
        self,
        action: str,
        obj: str | None,
        execution: int,
        update: Callable[[float], None],
        timing: str | None = None,
    ) -> None:
        n = self._frames(timing or action)
        for i in range(n):
            update((i + 1) / n)
            if self.held is not None and self._rel is not None:
                rel_pos, rel_rot = self._rel
                placed = self.objects[self.held]
                placed.pos = self.hand_pos + self.hand_rot @ rel_pos
                placed.rot = self.hand_rot @ rel_rot
            self.steps.append(
                Step(
                    self.hand_pos.copy(),
                    self.hand_rot.copy(),
                    self.closure,
                    {k: (p.pos.copy(), p.rot.copy()) for k, p in self.objects.items()},
                    self.lever,
                    self.held,
                    action,
                    obj,
                    execution,
                )
            )

    def _attach(self, name: str) -> None:
        p = self.objects[name]
        self.held = name
        self._rel = (self.hand_rot.T @ (p.pos - self.hand_pos), self.hand_rot.T @ p.rot)

    def _approach(self, target: np.ndarray) -> np.ndarray:
        d = target - self.arm.shoulder
        return np.array([d[0], d[1], 0.0]) / np.hypot(d[0], d[1])

    def _reach(self, target: np.ndarray, via: np.ndarray, rot1: np.ndarray) -> Callable[[float], None]:
        """Update function moving the hand along a quadratic Bezier through ``via`` to ``target``."""
        p0, a0, a1 = self.hand_pos.copy(), self.hand_rot[:, 0].copy(), rot1[:, 0]

        def update(s: float) -> None:
            e = minjerk(s)
            self.hand_pos = (1 - e) ** 2 * p0 + 2 * (1 - e) * e * via + e * e * target
            a = (1 - e) * a0 + e * a1
            self.hand_rot = hand_rotation(a)

        return update

    # -- idle ------------------------------------------------------------------------------
    def rest(self, to: np.ndarray | None = None, timing: str = IDLE) -> None:
        """Idle: holding still or, with ``to``, retracting/moving the open hand there."""
        if to is None or self.held is not None:
            self._segment(IDLE, None, -1, lambda s: None)
            return
        target = np.asarray(to, float)
        rot1 = hand_rotation(self._approach(target))
        via = (self.hand_pos + target) / 2 + UP * 0.04
        reach = self._reach(target, via, rot1)
        c0 = self.closure

        def retract(s: float) -> None:
            reach(s)
            self.closure = c0 * (1 - min(1.0, 2 * s))

        self._segment(IDLE, None, -1, retract, timing)

    def retract_point(self) -> np.ndarray:
        back = self.arm.shoulder - self.hand_pos
        back[2] = 0
        return self.hand_pos + back / np.linalg.norm(back) * 0.12 + UP * 0.05

    # -- actions ---------------------------------------------------------------------------
    def grasp(self, name: str, execution: int) -> None:
        """An idle reach to 9 cm before the grasp point (fast: the transport phase is not an
        action of the paper), then the grasp itself: a slow final approach that closes the hand."""
        p = self.objects[name]
        u = self._approach(p.pos)
        h = p.spec.height
        if h < 0.05:
            target = p.pos + UP * (h + 0.02 * self.arm.scale) - u * 0.01
        else:
            target = p.pos + UP * min(0.6 * h, h - 0.03) - u * (grip_radius(p.spec) + 0.022 * self.arm.scale)
        pre = target - u * 0.09 + UP * 0.04 + np.cross(UP, u) * self.rng.uniform(-0.025, 0.025)
        self.rest(pre, timing="reach")
        p0, a0 = self.hand_pos.copy(), self.hand_rot[:, 0].copy()
        a1 = hand_rotation(u)[:, 0]

        def update(s: float) -> None:
            e = minjerk(s)
            self.hand_pos = p0 + (target - p0) * e
            self.hand_rot = hand_rotation((1 - e) * a0 + e * a1)
            self.closure = max(0.0, (s - 0.6) / 0.4)

        self._segment("grasp", name, execution, update)
        self._attach(name)

    def move(self, name: str, dest_xy: np.ndarray, execution: int, min_z: float = 0.0) -> None:
        p0 = self.hand_pos.copy()
        base = self.objects[name].pos
        lift = max(0.10 + self.rng.uniform(0.0, 0.04), min_z) - base[2]
        delta = np.array([dest_xy[0] - base[0], dest_xy[1] - base[1], max(lift, 0.0)])
        side = np.cross(UP, delta / (np.linalg.norm(delta) + 1e-9)) * self.rng.uniform(-0.025, 0.025)

        def update(s: float) -> None:
            e = minjerk(s)
            up = minjerk(min(1.0, s / 0.45))
            self.hand_pos = (
                p0 + np.array([delta[0] * e, delta[1] * e, delta[2] * up]) + side * np.sin(np.pi * s)
            )

        self._segment("move", name, execution, update)

    def tilt(self, name: str, toward_xy: np.ndarray, execution: int) -> None:
        d = np.array([toward_xy[0] - self.hand_pos[0], toward_xy[1] - self.hand_pos[1], 0.0])
        axis = np.cross(UP, d / (np.linalg.norm(d) + 1e-9))
        peak = np.radians(self.rng.uniform(55.0, 80.0))
        r0, p0 = self.hand_rot.copy(), self.hand_pos.copy()

        def update(s: float) -> None:
            angle = peak * np.sin(np.pi * s)
            self.hand_rot = rotation_about(axis, angle) @ r0
            self.hand_pos = p0

        self._segment("tilt", name, execution, update)

    def put_down(self, name: str, base_z: float, execution: int) -> None:
        p0 = self.hand_pos.copy()
        drop = self.objects[name].pos[2] - base_z
        back = -self.hand_rot[:, 0].copy()
        back[2] = 0

        def update(s: float) -> None:
            if s <= 0.75:
                self.hand_pos = p0 - UP * drop * minjerk(s / 0.75)
                return
            r = (s - 0.75) / 0.25
            if self.held is not None:
                self.held, self._rel = None, None
            self.closure = 1.0 - r
            self.hand_pos = p0 - UP * (drop - 0.015 * r) + back * 0.03 * r

        self._segment("put_down", name, execution, update)

    def lever_top(self) -> np.ndarray:
        t = self.objects["toaster"]
        return t.pos + t.rot @ (np.asarray(LEVER.offset) + np.array([0.0, 0.0, LEVER.size[2]]))

    def push_down(self, execution: int) -> None:
        top = self.lever_top()
        p0 = self.hand_pos.copy()
        contact = top + UP * 0.02 * self.arm.scale
        self.hand_rot = hand_rotation(self._approach(top))

        def update(s: float) -> None:
            if s < 0.3:
                self.hand_pos = p0 + (contact - p0) * minjerk(s / 0.3)
            elif s < 0.8:
                r = minjerk((s - 0.3) / 0.5)
                self.lever = r
                self.hand_pos = contact - UP * LEVER_TRAVEL * r
            else:
                self.hand_pos = contact - UP * (LEVER_TRAVEL - 0.03 * (s - 0.8) / 0.2)
            self.closure = 0.35

        self._segment("push_down", "toaster", execution, update)

    def hover_lever(self) -> np.ndarray:
        return self.lever_top() + UP * (0.02 * self.arm.scale + 0.06)
