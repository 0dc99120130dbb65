"""Frame <-> numpy arrays, without copies on the way in (``np.frombuffer`` views are read-only)."""

from __future__ import annotations

import numpy as np

from procmem.errors import SchemaError
from procmem.wire.messages import Frame


def frame_arrays(frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    """(colour HxWx3 uint8 in the frame's encoding, depth HxW uint16) as read-only views.

    Raises SchemaError when the byte lengths disagree with width and height.
    """
    h, w = frame.height, frame.width
    if len(frame.color) != h * w * 3 or len(frame.depth) != h * w * 2:
        raise SchemaError(
            "Frame",
            f"{w}x{h} needs {h * w * 3} colour and {h * w * 2} depth bytes, got "
            f"{len(frame.color)} and {len(frame.depth)}",
            "size_mismatch",
        )
    color = np.frombuffer(frame.color, np.uint8).reshape(h, w, 3)
    depth = np.frombuffer(frame.depth, "<u2").reshape(h, w)
    return color, depth


def bgr_of(frame: Frame, color: np.ndarray) -> np.ndarray:
    """The colour image in BGR order (OpenCV's), converting rgb8 frames."""
    return color[..., ::-1] if frame.color_encoding == "rgb8" else color


def make_frame(
    *,
    seq: int,
    stamp_ns: int,
    bgr: np.ndarray,
    depth: np.ndarray,
    depth_scale: float,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    frame_id: str = "camera",
    gravity: list[float] | None = None,
) -> Frame:
    """A bgr8 Frame from arrays (depth must already be uint16 in ``depth_scale`` units per metre)."""
    if bgr.shape[:2] != depth.shape or bgr.ndim != 3 or bgr.shape[2] != 3:
        raise ValueError(f"colour {bgr.shape} and depth {depth.shape} disagree")
    return Frame(
        seq=seq,
        stamp_ns=stamp_ns,
        frame_id=frame_id,
        width=int(depth.shape[1]),
        height=int(depth.shape[0]),
        color_encoding="bgr8",
        color=np.ascontiguousarray(bgr, np.uint8).tobytes(),
        depth=np.ascontiguousarray(depth, "<u2").tobytes(),
        depth_scale=float(depth_scale),
        fx=float(fx),
        fy=float(fy),
        cx=float(cx),
        cy=float(cy),
        gravity=None if gravity is None else [float(v) for v in gravity],
    )
