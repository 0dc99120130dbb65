"""The renderer's pieces: ray casting of each primitive, the camera, and the depth sensor model."""

from __future__ import annotations

import numpy as np
import pytest

from procmem.core.sim.camera import Camera, intrinsics
from procmem.core.sim.sensor import FB8, RANGE_M, Sensor
from procmem.core.sim.shapes import box, cylinder, ellipsoid

ORIGIN = np.array([0.0, 0.0, -2.0], np.float32)


def ray_z() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One ray heading along +z."""
    return np.zeros(1, np.float32), np.zeros(1, np.float32), np.ones(1, np.float32)


@pytest.mark.parametrize(
    ("shape", "size", "t", "normal"),
    [
        (box, (0.5, 0.3, 0.2), 1.8, (0, 0, -1)),
        (cylinder, (0.4, 0.4, 0.25), 1.75, (0, 0, -1)),
        (ellipsoid, (0.2, 0.3, 0.5), 1.5, (0, 0, -2.0)),
    ],
)
def test_primitives_hit_at_the_analytic_depth(shape, size, t, normal) -> None:  # type: ignore[no-untyped-def]
    o = ORIGIN.copy()
    dx, dy, dz = ray_z()
    th, nx, ny, nz = shape(np.array(size, np.float32), o, dx, dy, dz)
    assert th[0] == pytest.approx(t, abs=1e-5)
    n = np.array([nx[0], ny[0], nz[0]])
    assert n / np.linalg.norm(n) == pytest.approx(np.array(normal) / np.linalg.norm(normal), abs=1e-5)
    o[0] = 1.0  # beside every shape: a miss
    assert np.isinf(shape(np.array(size, np.float32), o, dx, dy, dz)[0][0])


def test_cylinder_side_hit_and_qvga_intrinsics() -> None:
    o = np.array([-2.0, 0.0, 0.0], np.float32)
    t, nx, ny, nz = cylinder(np.array([0.5, 0.5, 1.0]), o, np.ones(1), np.zeros(1), np.zeros(1))
    assert t[0] == pytest.approx(1.5) and (nx[0], ny[0], nz[0]) == pytest.approx((-1, 0, 0))
    assert intrinsics(320, 240) == (285.1711, 159.5, 119.5)
    assert intrinsics(640, 480) == (570.3422, 319.5, 239.5)


def plane_depth(cam: Camera, noise: float, frames: int) -> np.ndarray:
    """Depth images of a plane facing the camera at 1 m."""
    z = np.full((cam.height, cam.width), 1.0, np.float32)
    cos = np.ones_like(z)
    sensor = Sensor(cam.width, cam.height, cam.fx, seed=3, level=noise)
    return np.stack([sensor.depth_mm(z, cos, f) for f in range(frames)]).astype(float)


def test_depth_noise_quantisation_and_range() -> None:
    cam = Camera.carmine(160, 120, 1.0, 40.0, 0.0)
    d = plane_depth(cam, 1.0, 2)
    valid = d[0][d[0] > 0]
    sigma_mm = 1000 * (0.0012 + 0.0019 * 0.6**2)
    assert abs(valid.mean() - 1000) < 1.0
    assert 0.6 * sigma_mm < valid.std() < 1.8 * sigma_mm
    disparities = np.unique(np.rint(FB8 * 1000 / valid))
    assert set(np.unique(valid)) == set(np.rint(FB8 * 1000 / disparities))  # only disparity steps
    assert 0.001 < np.mean(d[0] == 0) < 0.01  # speckle holes
    assert 0 < np.mean(d[0] != d[1]) < 0.02  # mostly fixed-pattern, some flicker
    ideal = plane_depth(cam, 0.0, 1)[0]
    assert len(np.unique(ideal)) == 1 and abs(ideal[0, 0] - 1000) <= 3  # no noise, no holes
    sensor = Sensor(cam.width, cam.height, cam.fx, seed=3, level=0.0)
    far = np.full((cam.height, cam.width), RANGE_M[1] + 0.05, np.float32)
    near = np.full_like(far, RANGE_M[0] - 0.05)
    assert not sensor.depth_mm(far, np.ones_like(far), 0).any()
    assert not sensor.depth_mm(near, np.ones_like(near), 0).any()


def test_projector_shadow_beside_a_step() -> None:
    """A box 40 cm in front of a wall leaves a no-return band on its left (projector on the right),
    as wide as the disparity step f b (1/z_box - 1/z_wall)."""
    w, h = 160, 120
    z = np.full((h, w), 1.2, np.float32)
    z[40:80, 80:120] = 0.8
    d = Sensor(w, h, 142.6, seed=1, level=0.0).depth_mm(z, np.ones_like(z), 0)
    band = int(142.6 * 0.075 * (1 / 0.8 - 1 / 1.2) - 0.25)
    assert band == 4
    row = d[60]
    assert not row[80 - band : 80].any() and row[: 80 - band].all() and row[80:].all()
    assert d[20].all()  # rows without the box have no shadow
