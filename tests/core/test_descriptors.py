import numpy as np
import pytest

from procmem.core.descriptors import sift_at_centre

RAMP = (np.arange(32) * 7).astype(np.uint8)


def orientation_histogram(descriptor: np.ndarray) -> np.ndarray:
    """The 8-bin orientation histogram of a descriptor, summed over its 4x4 spatial bins.

    OpenCV's layout is (row, column, orientation); orientation bin k covers k*45 degrees with
    the y axis pointing up (a brightness increase to the right is bin 0, downwards is bin 6).
    """
    return np.asarray(descriptor).reshape(4, 4, 8).sum(axis=(0, 1))


@pytest.mark.parametrize(
    ("patch", "bin_"),
    [
        (np.tile(RAMP, (32, 1)), 0),  # brighter to the right: 0 degrees
        (np.tile(RAMP[::-1, None], (1, 32)), 2),  # brighter upwards: 90 degrees (y up)
        (np.tile(RAMP[::-1], (32, 1)), 4),  # brighter to the left: 180 degrees
        (np.tile(RAMP[:, None], (1, 32)), 6),  # brighter downwards: 270 degrees
    ],
)
def test_known_gradient_lands_in_its_orientation_bin(patch, bin_):
    desc = sift_at_centre(patch[None])
    assert desc.shape == (1, 128)
    hist = orientation_histogram(desc[0])
    assert int(np.argmax(hist)) == bin_
    assert hist[bin_] > 0.9 * hist.sum()


def test_gaussian_weighting_favours_central_bins_and_norm_is_one():
    desc = sift_at_centre(np.tile(RAMP, (32, 1))[None])[0]
    spatial = desc.reshape(4, 4, 8).sum(axis=2)
    assert spatial[1:3, 1:3].min() >= spatial[[0, 0, 3, 3], [0, 3, 0, 3]].max()
    assert abs(np.linalg.norm(desc) - 1.0) < 0.01


def test_mosaic_equals_one_patch_at_a_time():
    rng = np.random.default_rng(0)
    patches = rng.integers(0, 256, (4, 32, 32), dtype=np.uint8)
    together = sift_at_centre(patches)
    apart = np.vstack([sift_at_centre(p[None]) for p in patches])
    assert np.array_equal(together, apart)
    assert sift_at_centre(np.zeros((0, 32, 32), np.uint8)).shape == (0, 128)
