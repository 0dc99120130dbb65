import numpy as np
import pytest

from procmem.core.depth import depth_edges, fill_holes


def test_hole_is_filled_from_the_side_of_the_same_colour():
    depth = np.full((9, 12), 1.0, np.float32)
    depth[:, 6:] = 2.0
    grey = np.zeros((9, 12), np.uint8)
    grey[:, 6:] = 200
    depth[4, 5] = 0.0  # hole on the dark, near side, next to the far bright side
    depth[4, 6] = 0.0  # hole on the bright, far side
    out = fill_holes(depth, grey, radius=2)
    assert out[4, 5] == np.float32(1.0)
    assert abs(out[4, 6] - 2.0) < 1e-6


def test_valid_depth_is_unchanged_and_isolated_holes_stay_holes():
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.5, 1.5, (20, 20)).astype(np.float32)
    depth[::3, ::4] = 0.0
    depth[15:20, 15:20] = 0.0  # a 5x5 hole: its centre has no valid pixel within radius 2
    grey = rng.integers(0, 255, (20, 20), dtype=np.uint8)
    out = fill_holes(depth, grey, radius=2)
    valid = depth > 0
    assert np.array_equal(out[valid], depth[valid])
    assert out[17, 17] == 0.0 and out[19, 19] == 0.0
    filled = ~valid
    filled[15:20, 15:20] = False
    assert (out[filled] > 0).all()
    assert out[filled].min() >= depth[valid].min() and out[filled].max() <= depth[valid].max()


def test_hole_value_is_the_weighted_mean_of_valid_neighbours():
    depth = np.array([[1.0, 0.0, 3.0]], np.float32)
    out = fill_holes(depth, np.zeros((1, 3), np.uint8), radius=1)
    assert abs(out[0, 1] - 2.0) < 1e-6  # equal distance and colour: plain mean


def test_holes_at_the_image_edge_are_filled_from_pixels_inside_it():
    depth = np.full((6, 7), 3.0, np.float32)
    depth[:, 0] = 0.0  # holes on the left edge (their neighbours' x would be -1 and -2)
    depth[:, 1] = 2.0
    depth[0, :] = 0.0  # and on the top edge
    grey = np.zeros((6, 7), np.uint8)
    out = fill_holes(depth, grey, radius=2)
    dy, dx = np.mgrid[-2:3, -2:3]
    spatial = np.exp(-(dy**2 + dx**2) / (2.0 * 1.5**2))
    for y, x in [(0, 0), (3, 0), (5, 0), (0, 4), (0, 6)]:
        inside = (y + dy >= 0) & (y + dy < 6) & (x + dx >= 0) & (x + dx < 7)
        values = np.where(inside, depth[np.clip(y + dy, 0, 5), np.clip(x + dx, 0, 6)], 0.0)
        weight = spatial * (values > 0)
        assert abs(out[y, x] - (weight * values).sum() / weight.sum()) < 1e-6


def test_filling_many_holes_in_pieces_gives_the_same_depth(monkeypatch: pytest.MonkeyPatch) -> None:
    from procmem.core import depth as module

    rng = np.random.default_rng(3)
    depth = rng.uniform(0.5, 2.0, (30, 40)).astype(np.float32)
    depth[rng.random((30, 40)) < 0.3] = 0.0
    grey = rng.integers(0, 255, (30, 40), dtype=np.uint8)
    whole = fill_holes(depth, grey)
    monkeypatch.setattr(module, "MAX_REMAP", 7)  # the gathers of one call in several remaps
    assert fill_holes(depth, grey).tobytes() == whole.tobytes()


def test_depth_edges_mark_the_far_side_only():
    depth = np.full((4, 6), 0.6, np.float32)
    depth[:, 3:] = 1.0
    edges = depth_edges(depth)
    assert edges[:, 3].all() and not edges[:, 2].any()
    assert edges.sum() == 4
    assert not depth_edges(np.full((4, 6), 0.8, np.float32)).any()


def test_depth_edges_ignore_missing_depth_and_small_jumps():
    depth = np.full((3, 5), 1.0, np.float32)
    depth[1, 2] = 0.0  # no return: its valid neighbours are not cut
    depth[:, 4] = 1.029  # 2.9 cm farther, under 1 cm + 2 % of 1 m: no jump
    edges = depth_edges(depth)
    assert not edges[depth > 0].any()
    depth[:, 4] = 1.031  # 3.1 cm: a jump, marked on the far side
    edges = depth_edges(depth)
    assert edges[:, 4].all() and edges[depth > 0].sum() == 3


def test_height_steps_mark_the_lower_side_of_a_step():
    from procmem.core.depth import height_steps

    h = np.zeros((3, 6), np.float32)
    h[:, 3:] = 0.03  # something 3 cm tall from column 3 on
    steps = height_steps(h, 0.012)
    assert steps[:, 2].all() and steps.sum() == 3
    ramp = np.tile(np.linspace(0, 0.05, 6, dtype=np.float32), (3, 1))  # 1 cm per pixel: a slope
    assert not height_steps(ramp, 0.012).any()


def test_color_weights_follow_the_grey_difference():
    from procmem.core.depth import _color_weights, _kernel

    grey = np.array([[0, 10, 255], [100, 100, 0]], np.uint8)  # (offset, hole)
    centre = np.array([0, 100, 255], np.uint8)
    expected = np.exp(-(np.abs(grey.astype(np.float32) - centre) ** 2) / (2.0 * 12.0**2))
    weights = _color_weights(grey, centre, _kernel(0, 1.0, 12.0)[2])
    assert weights.dtype == np.float32 and weights.shape == (2, 3)
    np.testing.assert_allclose(weights, expected, rtol=1e-6)
    assert weights[0, 0] == weights[1, 1] == 1.0  # zero difference
