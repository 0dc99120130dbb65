"""The renderer: determinism, the executions it performs, ground truth against the pixels."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from procmem.adapters.sim import sim_controls, sim_frame, sim_frames
from procmem.core.sim import EPOCH_NS, SCENARIOS, SimConfig, Simulation
from procmem.core.sim.objects import CATALOG, SKIN_TONES
from procmem.core.tasks import TASKS


def executions(sim: Simulation) -> list[tuple[str | None, str]]:
    """(object, action) of each execution index, in order, from the per-frame ground truth."""
    seen: dict[int, tuple[str | None, str]] = {}
    for step in sim.script.steps:
        if step.execution >= 0:
            assert seen.setdefault(step.execution, (step.object, step.action)) == (step.object, step.action)
        else:
            assert step.action == "idle" and step.object is None
    assert sorted(seen) == list(range(len(seen)))
    return [seen[i] for i in range(len(seen))]


@pytest.mark.parametrize("task", list(TASKS))
def test_task_performs_exactly_the_papers_executions(task: str) -> None:
    sim = Simulation(SimConfig(task, seed=5, fps=10))
    assert executions(sim) == list(TASKS[task])
    before, after = sim_controls(sim)
    assert [(c.command, c.task, c.frame_seq) for c in before] == [("start", task, -1)]
    assert [(c.command, c.frame_seq) for c in after] == [("end", len(sim) - 1)]
    steps = sim.script.steps
    assert steps[0].action == "idle" and steps[-1].action == "idle"
    # every execution is separated from the next by idle frames
    changes = [i for i in range(1, len(steps)) if steps[i].execution != steps[i - 1].execution]
    assert all(steps[i].execution == -1 or steps[i - 1].execution == -1 for i in changes)


def test_cue_renders_the_first_k_executions_after_a_reset() -> None:
    sim = Simulation(SimConfig("toast-bread", seed=9, fps=10, executions=2))
    assert executions(sim) == list(TASKS["toast-bread"][:2])
    before, after = sim_controls(sim)
    assert [(c.command, c.frame_seq) for c in before] == [("reset", -1)] and after == []


def test_a_cue_of_every_execution_is_still_a_cue_not_a_demonstration() -> None:
    whole = SimConfig("sort-toys", seed=9, fps=10, executions=len(TASKS["sort-toys"]))
    assert [c.command for c in sum(sim_controls(Simulation(whole)), [])] == ["start", "end"]
    cue = Simulation(SimConfig("sort-toys", seed=9, fps=10, executions=3, cue=True))
    assert executions(cue) == list(TASKS["sort-toys"])
    assert [c.command for c in sum(sim_controls(cue), [])] == ["reset"]


def test_random_scenario_has_every_action_and_no_marks() -> None:
    sim = Simulation(SimConfig("random", seed=2, fps=10, executions=30))
    acts = {a for _, a in executions(sim)}
    assert {"grasp", "move", "put_down"} <= acts and len(executions(sim)) >= 30
    assert sim_controls(sim) == ([], [])


def test_same_arguments_same_pixels_other_seed_other_scene() -> None:
    cfg = SimConfig("sort-toys", seed=3, fps=10)
    a, b = Simulation(cfg), Simulation(cfg)
    for seq in (0, len(a) // 2):
        ca, da, _ = a.images(seq)
        cb, db, _ = b.images(seq)
        assert np.array_equal(ca, cb) and np.array_equal(da, db)
    other = Simulation(SimConfig("sort-toys", seed=4, fps=10))
    assert not np.array_equal(a.images(0)[1], other.images(0)[1])


def test_unknown_scenario_is_refused() -> None:
    assert "random" in SCENARIOS
    with pytest.raises(ValueError, match="unknown scenario"):
        Simulation(SimConfig("juggle"))


def heights(sim: Simulation, depth: np.ndarray) -> np.ndarray:
    """Height above the table (world z) of every pixel's depth; nan where there is no return."""
    cam = sim.camera
    z = depth.astype(np.float64) / 1000.0
    pts = np.stack([cam.xn[None, :] * z, cam.yn[:, None] * z, z], -1)
    world = pts @ cam.rot + cam.centre
    return np.where(depth > 0, world[..., 2], np.nan)


@pytest.mark.parametrize("task", list(TASKS))
@pytest.mark.slow
def test_ground_truth_masks_stand_above_the_table_in_the_depth(task: str) -> None:
    sim = Simulation(SimConfig(task, seed=1, fps=10, distractors=1))
    checked = 0
    for seq in range(0, len(sim), 7):
        frame, truth = sim_frame(sim, seq)
        depth = np.frombuffer(frame.depth, "<u2").reshape(frame.height, frame.width)
        h = heights(sim, depth)
        covered = np.zeros(depth.shape, bool)
        for obj in truth.objects:
            x, y, w, bh = obj.box
            mask = np.unpackbits(np.frombuffer(obj.mask, np.uint8), count=w * bh).reshape(bh, w).astype(bool)
            covered[y : y + bh, x : x + w] |= mask
            hm = h[y : y + bh, x : x + w][mask]
            hm = hm[np.isfinite(hm)]
            if hm.size >= 40:
                assert np.mean(hm > 0.005) > 0.9, (task, seq, obj.label)
                checked += 1
        if truth.hand_box is not None:
            x, y, w, bh = truth.hand_box
            covered[y : y + bh, x : x + w] = True
        rest = h[~covered]
        rest = rest[np.isfinite(rest)]
        assert np.mean(np.abs(rest) < 0.012) > 0.95, (task, seq)
    assert checked > 10


@pytest.mark.slow
def test_ground_truth_follows_the_execution() -> None:
    sim = Simulation(SimConfig("pour-bottle", seed=2, fps=10))
    moving = []
    for seq, step in enumerate(sim.script.steps):
        _, truth = sim_frame(sim, seq)
        assert (truth.action, truth.object, truth.execution) == (step.action, step.object, step.execution)
        held = [o.label for o in truth.objects if o.held]
        if step.action in ("move", "tilt"):
            assert held == ["bottle"] and truth.hand_box is not None
            if step.action == "move":
                moving.append(next(o.box for o in truth.objects if o.label == "bottle"))
        for o in truth.objects:
            assert 0 < o.visible_fraction <= 1 and o.box[2] > 0 and o.box[3] > 0
    xs = [b[0] + b[2] / 2 for b in moving]
    assert max(xs) - min(xs) > 20  # the carried bottle crosses the image


def test_object_colours_are_outside_the_skin_range_and_skin_is_inside() -> None:
    """Chai & Ngan's YCrCb skin box, under the renderer's darkest and brightest lighting."""

    def skin(rgb: tuple[float, float, float], light: float) -> bool:
        px = np.clip(np.array([[rgb[::-1]]]) * light * 255, 0, 255).astype(np.uint8)
        _, cr, cb = cv2.cvtColor(px, cv2.COLOR_BGR2YCrCb)[0, 0]
        return bool(133 <= cr <= 173 and 77 <= cb <= 127)

    for spec in CATALOG.values():
        for part in spec.parts:
            m = part.material
            for colour in (m.a, m.b) if m.pattern != "solid" else (m.a,):
                for light in (0.5, 0.8, 1.1):
                    assert not skin(colour, light), (spec.name, colour, light)
    for tone in SKIN_TONES:
        assert skin(tone, 0.8)


def test_drops_are_seeded_and_leave_the_scene_and_the_other_frames_alone() -> None:
    whole = Simulation(SimConfig("pour-bottle", seed=4, fps=30))
    dropped = Simulation(SimConfig("pour-bottle", seed=4, fps=30, drop=0.2))
    assert dropped.kept == Simulation(SimConfig("pour-bottle", seed=4, fps=30, drop=0.2)).kept
    assert 0.7 < len(dropped.kept) / len(whole) < 0.9 and len(whole) == len(dropped)
    seq = next(s for s in range(len(whole)) if s in dropped.kept and s > 20)
    assert np.array_equal(whole.images(seq)[1], dropped.images(seq)[1])
    published = [f.seq for f, _ in sim_frames(dropped)]
    assert published == dropped.kept
    assert sim_controls(dropped)[1][0].frame_seq == dropped.kept[-1]


def test_jittered_stamps_stay_in_order_and_near_the_frame_period() -> None:
    sim = Simulation(SimConfig("sort-toys", seed=2, fps=30, jitter=0.01))
    stamps = [sim.stamp_ns(s) for s in range(len(sim))]
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    nominal = [EPOCH_NS + round(s * 1e9 / 30) for s in range(len(sim))]
    off = np.abs(np.subtract(stamps, nominal)) / 1e9
    assert off.max() <= 0.01 and off.mean() > 0.002


def test_the_variation_settings_change_what_they_name() -> None:
    base = SimConfig("toast-bread", seed=3, fps=10)
    plain = Simulation(base)
    bgr0, depth0, r0 = plain.images(0)
    table = Simulation(dataclasses.replace(base, table=(0.2, 0.3, 0.5)))
    bgr1, depth1, _ = table.images(0)
    on_table = r0.ids == 0
    assert np.array_equal(depth0, depth1)  # colour only

    def blue(bgr: np.ndarray) -> float:
        return float(np.mean(bgr[on_table][:, 0].astype(float) - bgr[on_table][:, 2]))

    assert blue(bgr1) > blue(bgr0) + 20
    high = Simulation(dataclasses.replace(base, camera_height=0.45, camera_pitch=40))
    assert abs(float(high.camera.centre[2]) - 0.45) < 1e-9
    dark = Simulation(dataclasses.replace(base, skin_tone=3.0, hand_scale=1.2, brightness=0.7))
    assert dark.arm.skin == SKIN_TONES[3] and dark.arm.scale == 1.2 and dark.sensor.gain == 0.7
    assert executions(dark) == executions(plain)  # the demonstration itself is the seed's
    with pytest.raises(ValueError, match="beyond the sensor's range"):
        Simulation(dataclasses.replace(base, camera_height=1.1, camera_pitch=30))
    with pytest.raises(ValueError, match="drop"):
        Simulation(dataclasses.replace(base, drop=1.0))
