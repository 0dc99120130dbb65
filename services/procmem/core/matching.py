"""Box overlap and one-to-one matching of hypotheses to ground-truth objects (IoU >= 0.5)."""

from __future__ import annotations

from collections.abc import Sequence


def iou(a: Sequence[int], b: Sequence[int]) -> float:
    """Intersection over union of two [x, y, w, h] boxes."""
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    inter = max(w, 0) * max(h, 0)
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


def match_boxes(
    predicted: Sequence[Sequence[int]], truth: Sequence[Sequence[int]], threshold: float = 0.5
) -> dict[int, int]:
    """Greedy one-to-one matching, highest IoU first: {predicted index: truth index}."""
    pairs = sorted(
        ((iou(p, t), i, j) for i, p in enumerate(predicted) for j, t in enumerate(truth)),
        key=lambda x: (-x[0], x[1], x[2]),
    )
    matched: dict[int, int] = {}
    used: set[int] = set()
    for score, i, j in pairs:
        if score < threshold:
            break
        if i not in matched and j not in used:
            matched[i] = j
            used.add(j)
    return matched
