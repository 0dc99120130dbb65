"""A contact sheet: for each task, colour and depth side by side at the middle of each execution."""

from __future__ import annotations

import cv2
import numpy as np

from procmem.core.sim.simulation import SimConfig, Simulation
from procmem.core.tasks import TASKS

DEPTH_RANGE_MM = (350, 1400)


def depth_colour(depth_mm: np.ndarray) -> np.ndarray:
    """Depth as a turbo colour map over the sensor range, holes black."""
    lo, hi = DEPTH_RANGE_MM
    scaled = np.clip((depth_mm.astype(np.float32) - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
    out = cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)
    out[depth_mm == 0] = 0
    return out


def contact_sheet(seed: int = 1, fps: float = 10.0, distractors: int = 1, scale: float = 0.5) -> np.ndarray:
    """One row per task, one colour|depth tile per execution, labelled; BGR uint8."""
    rows = []
    width = 0
    for task in TASKS:
        sim = Simulation(SimConfig(task, seed, fps=fps, distractors=distractors))
        tiles = []
        for index, (obj, action) in enumerate(TASKS[task]):
            seqs = [i for i, s in enumerate(sim.script.steps) if s.execution == index]
            bgr, depth, _ = sim.images(seqs[len(seqs) // 2])
            tile = np.hstack([bgr, depth_colour(depth)])
            tile = cv2.resize(tile, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
            label = f"{task}: {action} {obj}" if index == 0 else f"{action} {obj}"
            cv2.putText(tile, label, (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
            tiles.append(cv2.copyMakeBorder(tile, 2, 2, 2, 2, cv2.BORDER_CONSTANT, value=(255, 255, 255)))
        row = np.hstack(tiles)
        width = max(width, row.shape[1])
        rows.append(row)
    return np.vstack(
        [
            cv2.copyMakeBorder(r, 0, 0, 0, width - r.shape[1], cv2.BORDER_CONSTANT, value=(255, 255, 255))
            for r in rows
        ]
    )
