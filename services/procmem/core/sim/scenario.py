"""Scenes and plans: where the objects stand, and which executions the demonstrator performs.

The four tasks follow ``procmem.core.tasks.TASKS`` exactly: the manipulated object starts on the
demonstrator's side (right), the target (flowerpot, cup, box, toaster) on the far side, and
``move`` carries the object next to or above the target. ``random`` performs random executions
on random objects, for training the object and action classifiers.
"""

from __future__ import annotations

import numpy as np

from procmem.core.sim.arm import rotation_about
from procmem.core.sim.objects import CATALOG
from procmem.core.sim.script import Placed, Script
from procmem.core.tasks import OBJECTS, TASKS

SCENARIOS: tuple[str, ...] = (*TASKS, "random")
REGION = (-0.30, 0.24, -0.10, 0.12)
"""x0, x1, y0, y1 of the table area objects stand on (metres, around the camera's look-at point)"""
TASK_SCENES: dict[str, tuple[str, str, str | None]] = {
    "water-flower": ("watering_pot", "flowerpot", None),
    "pour-bottle": ("bottle", "cup", None),
    "sort-toys": ("toy", "box", None),
    "toast-bread": ("bread", "toaster", "dish"),
}
"""task -> (object moved, target, support the moved object starts on)"""
Z = np.array([0.0, 0.0, 1.0])


def _yaw(angle: float) -> np.ndarray:
    return rotation_about(Z, angle)


def free_spot(
    rng: np.random.Generator,
    objects: dict[str, Placed],
    radius: float,
    skip: str | None = None,
    tries: int = 300,
) -> np.ndarray | None:
    """A point of REGION at least ``radius`` + their footprint (+2 cm) from every object on the table."""
    for _ in range(tries):
        xy = np.array([rng.uniform(REGION[0], REGION[1]), rng.uniform(REGION[2], REGION[3])])
        if all(
            np.hypot(*(xy - p.pos[:2])) > radius + p.spec.radius + 0.02
            for k, p in objects.items()
            if k != skip and p.pos[2] < 0.05
        ):
            return xy
    return None


def place(objects: dict[str, Placed], name: str, xy: np.ndarray, yaw: float, z: float = 0.0) -> None:
    objects[name] = Placed(CATALOG[name], np.array([xy[0], xy[1], z]), _yaw(yaw))


def add_distractors(
    rng: np.random.Generator, objects: dict[str, Placed], k: int, reserved: list[np.ndarray]
) -> None:
    """Up to ``k`` other object classes at free spots (never on a reserved drop spot)."""
    spare = [n for n in OBJECTS if n not in objects]
    for name in rng.permutation(spare)[:k]:
        spec = CATALOG[str(name)]
        for _ in range(20):
            xy = free_spot(rng, objects, spec.radius)
            if xy is not None and all(np.hypot(*(xy - r)) > spec.radius + 0.1 for r in reserved):
                place(objects, str(name), xy, rng.uniform(-np.pi, np.pi))
                break


def task_scene(task: str, rng: np.random.Generator, distractors: int) -> tuple[dict[str, Placed], np.ndarray]:
    """The objects of ``task`` and the spot next to (or in) the target where ``move`` carries to."""
    actor, target, support = TASK_SCENES[task]
    objects: dict[str, Placed] = {}
    a_xy = np.array([rng.uniform(0.04, 0.15), rng.uniform(-0.05, 0.07)])
    t_xy = np.array([rng.uniform(-0.27, -0.17), rng.uniform(-0.04, 0.08)])
    to_target = np.arctan2(*(t_xy - a_xy)[::-1])
    place(
        objects,
        target,
        t_xy,
        rng.uniform(-0.25, 0.25) if target in ("toaster", "box") else rng.uniform(-np.pi, np.pi),
    )
    if support is not None:
        place(objects, support, a_xy, rng.uniform(-np.pi, np.pi))
    z = CATALOG[support].height if support else 0.0
    place(objects, actor, a_xy, to_target if actor == "watering_pot" else rng.uniform(-np.pi, np.pi), z)
    if target in ("box", "toaster"):
        dest = t_xy
    else:
        away = (a_xy - t_xy) / np.hypot(*(a_xy - t_xy))
        dest = t_xy + away * (CATALOG[target].radius + CATALOG[actor].radius * 0.6 + 0.03)
    add_distractors(rng, objects, distractors, [dest])
    return objects, dest


def perform_task(script: Script, task: str, dest: np.ndarray, executions: int) -> None:
    """The first ``executions`` executions of the task's list, with idle gaps between them."""
    _, target, _ = TASK_SCENES[task]
    tgt = script.objects[target]
    drop_z = {"box": 0.008, "toaster": CATALOG["toaster"].height - 0.012}.get(target, 0.0)
    script.rest()
    for index, (obj, action) in enumerate(TASKS[task][:executions]):
        if action == "grasp":
            script.grasp(obj, index)
        elif action == "move":
            script.move(obj, dest, index, min_z=tgt.spec.height + 0.04 if drop_z else 0.0)
        elif action == "tilt":
            script.tilt(obj, tgt.pos[:2], index)
        elif action == "put_down":
            script.put_down(obj, drop_z, index)
        else:
            script.push_down(index)
        if index + 1 < executions and TASKS[task][index + 1][1] == "push_down":
            script.rest(script.hover_lever())
        elif script.held is None:
            script.rest(script.retract_point())
        else:
            script.rest()
    script.rest(script.rest_pos)


def random_scene(rng: np.random.Generator, distractors: int) -> dict[str, Placed]:
    """3-5 random objects (plus distractors) at free spots; the toaster in 2 scenes of 3."""
    objects: dict[str, Placed] = {}
    names = [str(n) for n in rng.permutation(OBJECTS)[: int(rng.integers(3, 6)) + distractors]]
    if "toaster" not in names and rng.random() < 0.5:
        names[-1] = "toaster"
    for name in names:
        spec = CATALOG[name]
        xy = free_spot(rng, objects, spec.radius)
        if xy is not None:
            yaw = rng.uniform(-0.25, 0.25) if name == "toaster" else rng.uniform(-np.pi, np.pi)
            place(objects, name, xy, yaw)
    if not any(p.spec.graspable for p in objects.values()):
        xy = free_spot(rng, objects, CATALOG["cup"].radius)
        place(objects, "cup", xy if xy is not None else np.array([0.1, 0.0]), 0.0)
    return objects


def perform_random(script: Script, rng: np.random.Generator, executions: int) -> None:
    """Episodes until ``executions`` are done: grasp, move, tilt (p 0.8), another move (p 0.3),
    put_down; or, when the toaster is there, push_down (p 0.35)."""
    done = 0
    script.rest()
    while done < executions:
        if "toaster" in script.objects and rng.random() < 0.35:
            script.lever = 0.0
            script.rest(script.hover_lever())
            script.push_down(done)
            done += 1
            script.rest(script.retract_point())
            continue
        graspable = sorted(n for n, p in script.objects.items() if p.spec.graspable)
        name = graspable[int(rng.integers(len(graspable)))]
        script.grasp(name, done)
        done += 1
        script.rest()
        dest = free_spot(rng, script.objects, script.objects[name].spec.radius, skip=name)
        steps = ["move"] + ["tilt"] * int(rng.random() < 0.8) + ["move"] * int(rng.random() < 0.3)
        for action in steps if dest is not None else []:
            if action == "tilt":
                script.tilt(name, script.objects[name].pos[:2] + rng.normal(0, 1, 2), done)
            else:
                assert dest is not None
                script.move(name, dest, done)
                dest = free_spot(rng, script.objects, script.objects[name].spec.radius, skip=name)
                if dest is None:
                    dest = script.objects[name].pos[:2].copy()
            done += 1
            script.rest()
        script.put_down(name, 0.0, done)
        done += 1
        script.rest(script.retract_point())
    script.rest(script.rest_pos)
