"""The figures: the demo's activations and the memory's learning curves.

The demo's, like the paper's Figs 9-12: one panel per cued task, one group of bars per cue length,
one bar per stored procedure. ``procmem eval memory --online``'s: accuracy against episodes
learned, one line per setting. Drawn with OpenCV (no plotting dependency) into an array; the caller
writes it.
"""

from __future__ import annotations

import cv2
import numpy as np

Activations = dict[str, dict[int, dict[str, float]]]
"""cued task -> cue length k -> procedure name -> activation T."""

_COLOURS = [(180, 119, 31), (14, 127, 255), (44, 160, 44), (40, 39, 214), (189, 103, 148), (75, 86, 140)]
_PANEL_W, _PANEL_H, _MARGIN = 440, 300, 50


def activation_table(acts: Activations, procedures: list[str], recognised: dict[tuple[str, int], str]) -> str:
    """A fixed-width table: one row per (cued task, k), one column per procedure, then the winner."""
    width = max(12, *(len(p) for p in procedures))
    head = f"{'cued task':<14}{'k':>2}  " + "".join(f"{p:>{width + 1}}" for p in procedures) + "  recognised"
    lines = [head, "-" * len(head)]
    for task, by_k in acts.items():
        for k in sorted(by_k):
            row = "".join(f"{by_k[k].get(p, 0.0):>{width + 1}.4f}" for p in procedures)
            lines.append(f"{task:<14}{k:>2}  {row}  {recognised.get((task, k), '-')}")
    return "\n".join(lines)


def activation_chart(acts: Activations, procedures: list[str]) -> np.ndarray:
    """A BGR image with one bar-chart panel per cued task (2 columns)."""
    tasks = list(acts)
    cols = 2
    rows = (len(tasks) + cols - 1) // cols
    legend_h = 30 + 22 * len(procedures)
    img = np.full((rows * _PANEL_H + legend_h, cols * _PANEL_W, 3), 255, np.uint8)
    for i, task in enumerate(tasks):
        _panel(img, (i % cols) * _PANEL_W, (i // cols) * _PANEL_H, task, acts[task], procedures)
    y0 = rows * _PANEL_H + 20
    for j, name in enumerate(procedures):
        y = y0 + 22 * j
        cv2.rectangle(img, (_MARGIN, y - 12), (_MARGIN + 16, y + 2), _COLOURS[j % len(_COLOURS)], -1)
        cv2.putText(
            img,
            f"procedure: {name}",
            (_MARGIN + 26, y),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
    return img


def _panel(
    img: np.ndarray, x0: int, y0: int, task: str, by_k: dict[int, dict[str, float]], procedures: list[str]
) -> None:
    left, top = x0 + _MARGIN, y0 + 40
    right, bottom = x0 + _PANEL_W - 20, y0 + _PANEL_H - 40
    text = (0, 0, 0)
    cv2.putText(
        img, f"cue from: {task}", (left, y0 + 24), cv2.FONT_HERSHEY_SIMPLEX, 0.55, text, 1, cv2.LINE_AA
    )
    for tick in (0.0, 0.5, 1.0):
        y = int(bottom - tick * (bottom - top))
        cv2.line(img, (left, y), (right, y), (220, 220, 220), 1)
        cv2.putText(img, f"{tick:.1f}", (x0 + 12, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, text, 1, cv2.LINE_AA)
    ks = sorted(by_k)
    group_w = (right - left) / max(1, len(ks))
    bar_w = max(2, int(group_w * 0.8 / max(1, len(procedures))))
    for gi, k in enumerate(ks):
        gx = left + gi * group_w + group_w * 0.1
        for j, name in enumerate(procedures):
            value = min(1.0, max(0.0, by_k[k].get(name, 0.0)))
            bx = int(gx + j * bar_w)
            cv2.rectangle(
                img,
                (bx, int(bottom - value * (bottom - top))),
                (bx + bar_w - 2, bottom),
                _COLOURS[j % len(_COLOURS)],
                -1,
            )
        label = f"{k} cue" + ("s" if k > 1 else "")
        cv2.putText(img, label, (int(gx), bottom + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, text, 1, cv2.LINE_AA)
    cv2.line(img, (left, bottom), (right, bottom), text, 1)
    cv2.line(img, (left, top), (left, bottom), text, 1)


def learning_curve_chart(curves: dict[str, list[float]], title: str) -> np.ndarray:
    """A BGR line chart of accuracy (0..1) against the number of episodes learned, one line per curve."""
    w, h = 2 * _PANEL_W, _PANEL_H + 80
    left, top, right, bottom = _MARGIN + 10, 40, w - 20, h - 70
    img = np.full((h, w, 3), 255, np.uint8)
    text = (0, 0, 0)
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(img, title, (left, 24), font, 0.5, text, 1, cv2.LINE_AA)
    n = max((len(c) for c in curves.values()), default=0)
    for tick in (0.0, 0.25, 0.5, 0.75, 1.0):
        y = int(bottom - tick * (bottom - top))
        cv2.line(img, (left, y), (right, y), (220, 220, 220), 1)
        cv2.putText(img, f"{tick:.2f}", (8, y + 4), font, 0.4, text, 1, cv2.LINE_AA)
    for x_tick in sorted({1, n, *range(0, n + 1, max(1, n // 5 // 10 * 10 or 1))} - {0}):
        x = int(left + (x_tick - 1) / max(1, n - 1) * (right - left))
        cv2.putText(img, str(x_tick), (x - 8, bottom + 18), font, 0.4, text, 1, cv2.LINE_AA)
    cv2.putText(img, "episodes learned", (w // 2 - 60, bottom + 40), font, 0.45, text, 1, cv2.LINE_AA)
    for i, (name, values) in enumerate(curves.items()):
        colour = _COLOURS[i % len(_COLOURS)]
        pts = [
            (
                int(left + j / max(1, n - 1) * (right - left)),
                int(bottom - min(1.0, max(0.0, v)) * (bottom - top)),
            )
            for j, v in enumerate(values)
        ]
        cv2.polylines(img, [np.array(pts, np.int32).reshape(-1, 1, 2)], False, colour, 2, cv2.LINE_AA)
        cv2.rectangle(img, (left + 190 * i, h - 22), (left + 190 * i + 16, h - 8), colour, -1)
        cv2.putText(
            img, name.replace("_", " "), (left + 190 * i + 24, h - 10), font, 0.45, text, 1, cv2.LINE_AA
        )
    cv2.line(img, (left, bottom), (right, bottom), text, 1)
    cv2.line(img, (left, top), (left, bottom), text, 1)
    return img
