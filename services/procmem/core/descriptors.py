"""One SIFT descriptor per 32x32 patch, at its centre (4x4 spatial bins x 8 orientations).

OpenCV's ``SIFT.compute`` on given keypoints does the Gaussian weighting and trilinear binning.
Keypoint size 16/3 makes its 4 bins span exactly the 32-pixel patch (bin width = 3*size/2), and
angle 0 must be explicit (the default -1 rotates the grid by a degree). The sampling window
reaches ~28 px from the centre, so each patch is reflect-padded by 16 px; all padded patches go
side by side into one image and one ``compute`` call (bit-identical to one call per patch).
Descriptors are divided by 512 (OpenCV scales them to L2 ~ 512) so they are ~unit length.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

PATCH = 32
PAD = 16
KEYPOINT_SIZE = 16.0 / 3.0
DIM = 128
SCALE = 512.0


@functools.cache
def _sift() -> cv2.SIFT:
    return cv2.SIFT.create()


def sift_at_centre(patches: np.ndarray) -> np.ndarray:
    """(n, 128) float32 descriptors of (n, 32, 32) uint8 patches; (0, 128) for none."""
    patches = np.asarray(patches, np.uint8).reshape(-1, PATCH, PATCH)
    n = len(patches)
    if n == 0:
        return np.zeros((0, DIM), np.float32)
    side = PATCH + 2 * PAD
    mosaic = np.hstack([cv2.copyMakeBorder(p, PAD, PAD, PAD, PAD, cv2.BORDER_REFLECT_101) for p in patches])
    centre = PAD + (PATCH - 1) / 2.0
    kps = [cv2.KeyPoint(float(i * side + centre), float(centre), KEYPOINT_SIZE, 0.0) for i in range(n)]
    kept, desc = _sift().compute(mosaic, kps)
    if desc is None or len(kept) != n:
        raise ValueError(f"SIFT kept {0 if desc is None else len(kept)} of {n} keypoints")
    return (desc / SCALE).astype(np.float32)
