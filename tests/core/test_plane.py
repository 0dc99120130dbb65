import numpy as np

from procmem.core.plane import fit_plane, heights, sample_points
from tests.core.scenes import QVGA, plane_depth, tilted_normal


def test_recovers_a_known_plane_with_outliers():
    normal = tilted_normal(35.0)
    depth = plane_depth(normal, 0.75)
    rng = np.random.default_rng(3)
    depth += rng.normal(0, 0.002, depth.shape).astype(np.float32)
    depth[60:140, 100:200] -= 0.1  # a 10 cm slab standing on the table: outliers
    pts = sample_points(depth, QVGA, 8)
    assert len(pts) == 30 * 40
    plane = fit_plane(pts, threshold=0.01)
    assert plane is not None
    assert np.degrees(np.arccos(min(1.0, abs(plane.normal @ normal)))) < 0.5
    assert plane.normal @ normal > 0 and abs(plane.d - 0.75) < 0.003
    assert 0.75 < plane.inlier_fraction < 0.95


def test_heights_above_the_plane_are_positive_towards_the_camera():
    normal = tilted_normal(40.0)
    depth = plane_depth(normal, 0.8)
    plane = fit_plane(sample_points(depth, QVGA, 8))
    assert plane is not None
    above = depth * 0.9  # 10 % closer to the camera along each ray
    h_table, h_above = heights(depth, plane, QVGA), heights(above, plane, QVGA)
    assert np.abs(h_table).max() < 1e-4
    assert (h_above > 0).all()
    assert abs(h_above[120, 160] - 0.1 * 0.8) < 1e-3  # 0.1 * d at any pixel, by similar triangles


def test_no_plane_in_too_few_or_scattered_points():
    assert fit_plane(np.zeros((10, 3))) is None
    rng = np.random.default_rng(0)
    assert fit_plane(rng.uniform(-1, 1, (500, 3)), threshold=0.005) is None


def test_same_points_same_plane():
    depth = plane_depth(tilted_normal(), 0.8)
    pts = sample_points(depth, QVGA, 8)
    a, b = fit_plane(pts), fit_plane(pts)
    assert a is not None and b is not None and a.coefficients() == b.coefficients()


def test_planes_through_known_triples():
    from procmem.core.plane import _planes

    tri = np.array([[[0, 0, 1], [1, 0, 1], [0, 1, 1]], [[0, 0, 2], [0, 0, 2], [1, 1, 2]]], float)
    normals, d = _planes(tri)  # the second triple is degenerate and skipped
    assert normals.tolist() == [[0.0, 0.0, 1.0]] and d.tolist() == [-1.0]
    rng = np.random.default_rng(5)
    tri = rng.normal(size=(40, 3, 3))
    normals, d = _planes(tri)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    expected = cross / np.linalg.norm(cross, axis=1)[:, None]
    assert normals.tobytes() == expected.tobytes()
    assert d.tobytes() == (-np.einsum("ij,ij->i", expected, tri[:, 0])).tobytes()


def test_draws_are_one_generators_batches_in_turn():
    from procmem.core.plane import _draws

    rng = np.random.default_rng(5)
    expected = [rng.integers(0, 97, size=(k, 3)) for k in (4, 9, 4)]
    for _ in range(2):  # the second time the first batch comes from the cache
        draws = _draws(97, 5, 4, iter([9, 4]))
        for batch in expected:
            np.testing.assert_array_equal(next(draws), batch)


def test_the_stopping_rule_needs_only_find_planes_that_matter():
    """With ``min_count``, RANSAC stops after the draws that would have found a plane that large."""
    rng = np.random.default_rng(1)
    table = np.column_stack([rng.uniform(-0.5, 0.5, (300, 2)), np.full(300, 1.0)])
    clutter = rng.uniform(-0.5, 0.5, (900, 3)) + [0, 0, 1.5]
    points = np.vstack([table, clutter])
    loose = fit_plane(points, min_inlier_fraction=0.0)
    assert loose is not None and abs(abs(loose.normal[2]) - 1) < 1e-3 and abs(loose.d - 1.0) < 1e-3
    # a quarter of the points: k = log(1 - 0.999) / log(1 - 0.25^3) = 439 draws would be needed
    assert 300 < loose.iterations <= 1000
    # only planes of half the points matter: log(1 - 0.999) / log(1 - 0.5^3) = 52 draws
    quick = fit_plane(points, min_inlier_fraction=0.0, min_count=600)
    assert quick is not None and quick.iterations <= 52 + 12
