"""Reading test images: ``cv2.imread`` returns None for a missing file; here that fails the test."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def imread(path: str | Path, flags: int = cv2.IMREAD_COLOR) -> np.ndarray:
    """The image at ``path`` (as ``cv2.imread`` reads it with ``flags``)."""
    image = cv2.imread(str(path), flags)
    assert image is not None, f"cannot read {path}"
    return image
