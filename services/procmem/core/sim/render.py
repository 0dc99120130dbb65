"""Z-buffered ray casting of a list of primitives over a cached table, giving the ideal images.

Output of one render: camera depth z (inf = nothing), linear RGB radiance, |cos| of the angle
between surface normal and ray (for the sensor's noise and grazing holes), and two id maps: with
and without the arm (the second gives each object's unoccluded area for ``visible_fraction``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from procmem.core.sim.camera import Camera
from procmem.core.sim.objects import FLOOR, TABLE, Material
from procmem.core.sim.shapes import INTERSECT

BACKGROUND = 0
ARM = 254
TABLE_HALF_X, TABLE_NEAR_Y, TABLE_FAR_Y, FLOOR_Z = 0.75, -1.2, 0.55, -0.72


@dataclass(frozen=True)
class Instance:
    """One primitive placed in the world: owner id (object index + 1, or ARM), shape, pose."""

    ident: int
    kind: str
    size: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    material: Material


@dataclass
class Raster:
    """The ideal (noise-free) images of one frame."""

    z: np.ndarray
    rgb: np.ndarray
    cos: np.ndarray
    ids: np.ndarray
    ids_noarm: np.ndarray


class Renderer:
    """Renders instances for one camera; the table and floor are ray cast once, and the objects
    standing still are cached as a layer until one of them moves."""

    def __init__(
        self, camera: Camera, light_dir: np.ndarray, ambient: float = 0.45, table: Material = TABLE
    ) -> None:
        self.camera = camera
        self.table = table
        light = np.asarray(light_dir, np.float64)
        self.light_cam = (camera.rot @ (light / np.linalg.norm(light))).astype(np.float32)
        self.ambient = ambient
        self._table = self._cast_table()
        self._layer, self._layer_key = self._table, b""

    def _cast_table(self) -> Raster:
        cam = self.camera
        h, w = cam.height, cam.width
        rays = np.stack(np.broadcast_arrays(cam.xn[None, :], cam.yn[:, None], np.float32(1.0)), -1)
        world = rays @ cam.rot.astype(np.float32)  # world direction of each ray, camera-z scaled
        cz = float(cam.centre[2])
        z = np.full((h, w), np.inf, np.float32)
        rgb = np.zeros((h, w, 3), np.float32)
        ids = np.zeros((h, w), np.uint8)
        down = world[..., 2] < -1e-6
        with np.errstate(divide="ignore", invalid="ignore"):
            t_table = np.where(down, -cz / world[..., 2], np.inf)
            t_floor = np.where(down, (FLOOR_Z - cz) / world[..., 2], np.inf)
        px = cam.centre[0] + t_table * world[..., 0]
        py = cam.centre[1] + t_table * world[..., 1]
        on = down & (np.abs(px) < TABLE_HALF_X) & (py > TABLE_NEAR_Y) & (py < TABLE_FAR_Y)
        up_shade = self.ambient + (1 - self.ambient) * max(0.0, float(cam.rot.T[2] @ self.light_cam))
        albedo = self.table.albedo(px[on], py[on], np.zeros(int(on.sum())), np.zeros(int(on.sum())))
        z[on] = t_table[on]
        rgb[on] = albedo * up_shade
        floor = down & ~on
        z[floor] = t_floor[floor]
        rgb[floor] = np.asarray(FLOOR, np.float32) * up_shade
        rgb[~down] = 0.55
        cos = np.abs(world[..., 2] / np.linalg.norm(world, axis=-1)).astype(np.float32)
        return Raster(z, rgb, cos, ids, ids)

    def render(self, still: list[Instance], moving: list[Instance]) -> Raster:
        """Objects that did not move since the last call come from a cached layer; then the moving
        objects, then (after saving the arm-free id map) the arm."""
        key = b"".join(i.pos.tobytes() + i.rot.tobytes() + bytes([i.ident]) for i in still)
        if key != self._layer_key:
            layer = self._copy(self._table)
            for inst in still:
                self._draw(layer, inst)
            self._layer, self._layer_key = layer, key
        out = self._copy(self._layer)
        objects = [i for i in moving if i.ident < ARM]
        for inst in objects:
            self._draw(out, inst)
        out.ids_noarm = out.ids.copy()
        for inst in moving:
            if inst.ident >= ARM:
                self._draw(out, inst)
        return out

    @staticmethod
    def _copy(r: Raster) -> Raster:
        return Raster(r.z.copy(), r.rgb.copy(), r.cos.copy(), r.ids.copy(), r.ids_noarm)

    def _draw(self, out: Raster, inst: Instance) -> None:
        cam = self.camera
        rot = cam.rot @ inst.rot  # primitive -> camera
        centre = cam.to_camera(inst.pos)
        rect = cam.box_rect(centre, rot * np.asarray(inst.size, float))
        if rect is None:
            return
        x0, y0, x1, y1 = rect
        xn, yn = cam.xn[None, x0:x1], cam.yn[y0:y1, None]
        r = rot.astype(np.float32)
        dx = r[0, 0] * xn + r[1, 0] * yn + r[2, 0]
        dy = r[0, 1] * xn + r[1, 1] * yn + r[2, 1]
        dz = r[0, 2] * xn + r[1, 2] * yn + r[2, 2]
        o = (-(rot.T @ centre)).astype(np.float32)
        t, nx, ny, nz = INTERSECT[inst.kind](inst.size, o, dx, dy, dz)
        zr = out.z[y0:y1, x0:x1]
        hit = t < zr
        if not hit.any():
            return
        th = t[hit]
        hx, hy, hz = dx[hit], dy[hit], dz[hit]
        nl = np.stack([nx[hit], ny[hit], nz[hit]], -1).astype(np.float32)
        albedo = inst.material.albedo(o[0] + th * hx, o[1] + th * hy, o[2] + th * hz, nl[:, 2])
        n = nl @ r.T
        n /= np.sqrt(np.einsum("ij,ij->i", n, n))[:, None] + 1e-12
        ys, xs = np.nonzero(hit)
        facing = (n[:, 0] * xn[0, xs] + n[:, 1] * yn[ys, 0] + n[:, 2]) * cam.inv_len[y0 + ys, x0 + xs]
        cos = np.abs(facing)
        lit = (n @ self.light_cam) * np.where(facing > 0, -1.0, 1.0)
        shade = self.ambient + (1 - self.ambient) * np.maximum(lit, 0.0)
        zr[hit] = th
        out.rgb[y0:y1, x0:x1][hit] = albedo * shade[:, None]
        out.cos[y0:y1, x0:x1][hit] = cos
        out.ids[y0:y1, x0:x1][hit] = inst.ident
