"""What segmentation finds in a frame, as the core's other stages read it: hypotheses and the hand.

The wire carries the same fields (``procmem.wire.messages.Hypotheses``); ``procmem.adapters.hypotheses``
converts. Lengths are metres in the camera frame, boxes pixel ``[x, y, w, h]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Hypothesis:
    """One region of a frame: an object standing on the table, or the hand."""

    box: list[int]
    area: int
    centroid: list[float]
    """3-D centroid [x, y, z], metres."""
    height: float
    """Highest point above the surface it stands on, metres."""
    angle: float
    """Major-axis orientation in the image, degrees in [-90, 90)."""
    patch: np.ndarray
    """PATCH x PATCH uint8 grey patch of the box."""


@dataclass(frozen=True, slots=True)
class Hypotheses:
    """One frame's hypotheses, with the stream and timing recognition needs."""

    seq: int
    stamp_ns: int
    frame_id: str
    """The camera (stream) the frame came from."""
    width: int
    """Image width, pixels (sizes scale with it)."""
    plane: list[float] | None
    """Table plane [a, b, c, d] (a*x + b*y + c*z + d = 0), None when none was found."""
    objects: list[Hypothesis]
    hand: Hypothesis | None
