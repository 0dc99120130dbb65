"""The renderer's images and script -> Frame, GroundTruth and DemoControl messages."""

from __future__ import annotations

from collections.abc import Iterator

import cv2
import numpy as np

from procmem.adapters.frames import make_frame
from procmem.core.sim.render import ARM, Raster
from procmem.core.sim.simulation import FRAME_ID, Simulation
from procmem.core.tasks import TASKS
from procmem.wire.messages import DemoControl, Frame, GroundTruth, TruthObject

DEPTH_SCALE = 1000.0
"""Depth units per metre of the simulated sensor (``Sensor.depth_mm``: millimetres)."""


def sim_frame(sim: Simulation, seq: int) -> tuple[Frame, GroundTruth]:
    """Frame ``seq`` of the recording with its ground truth."""
    bgr, depth, r = sim.images(seq)
    cam, stamp = sim.camera, sim.stamp_ns(seq)
    frame = make_frame(
        seq=seq,
        stamp_ns=stamp,
        bgr=bgr,
        depth=depth,
        depth_scale=DEPTH_SCALE,
        fx=cam.fx,
        fy=cam.fy,
        cx=cam.cx,
        cy=cam.cy,
        frame_id=FRAME_ID,
    )
    return frame, sim_truth(sim, seq, stamp, r)


def sim_frames(sim: Simulation) -> Iterator[tuple[Frame, GroundTruth]]:
    """The published frames (every one but the dropped, ``sim.kept``), in order, with their
    ground truth."""
    for seq in sim.kept:
        yield sim_frame(sim, seq)


def sim_truth(sim: Simulation, seq: int, stamp_ns: int, r: Raster) -> GroundTruth:
    """What the renderer knows about frame ``seq``: visible objects, the hand, the current execution."""
    step = sim.script.steps[seq]
    objects = []
    for ident, name in enumerate(sim.names, start=1):
        vis = r.ids == ident
        n = int(np.count_nonzero(vis))
        if n == 0:
            continue
        x, y, w, h = cv2.boundingRect(vis.view(np.uint8))
        whole = int(np.count_nonzero(r.ids_noarm == ident))
        objects.append(
            TruthObject(
                label=name,
                box=[x, y, w, h],
                mask=np.packbits(vis[y : y + h, x : x + w]).tobytes(),
                visible_fraction=min(1.0, n / max(whole, 1)),
                held=step.held == name,
            )
        )
    arm = r.ids == ARM
    hand_box = list(cv2.boundingRect(arm.view(np.uint8))) if arm.any() else None
    return GroundTruth(
        seq=seq,
        stamp_ns=stamp_ns,
        objects=objects,
        hand_box=hand_box,
        object=step.object,
        action=step.action,
        execution=step.execution,
    )


def sim_controls(sim: Simulation) -> tuple[list[DemoControl], list[DemoControl]]:
    """(marks before the first frame, marks after the last): start/end for a full demonstration,
    reset for a cue (fewer executions than the task, or ``cue``), none for ``random``."""
    if sim.task is None:
        return [], []
    first = sim.stamp_ns(sim.kept[0]) - 1
    last_seq = sim.kept[-1]
    partial = sim.cfg.executions is not None and sim.cfg.executions < len(TASKS[sim.task])
    if sim.cfg.cue or partial:
        return [DemoControl(seq=0, stamp_ns=first, command="reset", task=sim.task, frame_seq=-1)], []
    start = DemoControl(seq=0, stamp_ns=first, command="start", task=sim.task, frame_seq=-1)
    end = DemoControl(
        seq=1, stamp_ns=sim.stamp_ns(last_seq) + 1, command="end", task=sim.task, frame_seq=last_seq
    )
    return [start], [end]
