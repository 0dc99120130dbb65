"""Frame -> core segmentation -> Hypotheses message, and a Hypotheses message -> core hypotheses.

The first is the segmentation service's adapter (and training's), the second recognition's.
"""

from __future__ import annotations

import numpy as np

from procmem.adapters.frames import bgr_of, frame_arrays
from procmem.core import hypotheses as core
from procmem.core.descriptors import PATCH
from procmem.core.plane import Intrinsics
from procmem.core.regions import Region
from procmem.core.segment import Segmentation, SegmentParams, segment
from procmem.core.skin import SkinHistogram
from procmem.errors import SchemaError
from procmem.wire import messages


def _hypothesis(r: Region) -> messages.Hypothesis:
    return messages.Hypothesis(
        box=r.box,
        area=r.area,
        centroid=r.centroid,
        height=r.height,
        angle=r.angle,
        patch=np.ascontiguousarray(r.patch, np.uint8).tobytes(),
    )


def unit(vector: list[float]) -> np.ndarray | None:
    """A message's direction as a unit vector, or None when it has none (zero or not finite)."""
    v = np.asarray(vector, np.float64)
    norm = float(np.linalg.norm(v))
    return v / norm if np.isfinite(norm) and norm > 0 else None


def segment_frame(
    frame: messages.Frame, params: SegmentParams | None = None, skin: SkinHistogram | None = None
) -> tuple[messages.Hypotheses, Segmentation]:
    """A Frame's Hypotheses message (and the arrays behind it); bad frames get a status, not an error."""
    try:
        color, depth_raw = frame_arrays(frame)
    except SchemaError:
        seg = Segmentation(status="size_mismatch")
    else:
        depth_m = np.multiply(depth_raw, np.float32(1.0 / frame.depth_scale), dtype=np.float32)
        seg = segment(
            np.ascontiguousarray(bgr_of(frame, color)),
            depth_m,
            Intrinsics(frame.fx, frame.fy, frame.cx, frame.cy),
            params or SegmentParams(),
            skin,
            None if frame.gravity is None else unit(frame.gravity),
        )
    msg = messages.Hypotheses(
        seq=frame.seq,
        stamp_ns=frame.stamp_ns,
        frame_id=frame.frame_id,
        width=frame.width,
        height=frame.height,
        status=seg.status,
        plane=seg.plane.coefficients() if seg.plane is not None else None,
        inlier_fraction=seg.plane.inlier_fraction if seg.plane is not None else 0.0,
        objects=[_hypothesis(r) for r in seg.objects],
        hand=_hypothesis(seg.hand) if seg.hand is not None else None,
    )
    return msg, seg


def _core_hypothesis(h: messages.Hypothesis) -> core.Hypothesis:
    if len(h.patch) != PATCH * PATCH:
        raise SchemaError(
            "Hypotheses", f"patch of {len(h.patch)} bytes, expected {PATCH * PATCH}", "bad_patch"
        )
    patch = np.frombuffer(h.patch, np.uint8).reshape(PATCH, PATCH)
    return core.Hypothesis(h.box, h.area, h.centroid, h.height, h.angle, patch)


def core_hypotheses(msg: messages.Hypotheses) -> core.Hypotheses:
    """The core view of a Hypotheses message (patches as read-only views of its bytes)."""
    return core.Hypotheses(
        seq=msg.seq,
        stamp_ns=msg.stamp_ns,
        frame_id=msg.frame_id,
        width=msg.width,
        plane=msg.plane,
        objects=[_core_hypothesis(h) for h in msg.objects],
        hand=_core_hypothesis(msg.hand) if msg.hand is not None else None,
    )
