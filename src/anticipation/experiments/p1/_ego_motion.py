"""The "ideal ego-motion of a flat world" baseline of ``p1.onestep`` (P1 §3.3's evidence).

Every retina pixel is taken to show the floor; its floor point is moved by the exact arc of the
commanded wheel speeds (2 s) and looked up (bilinearly) in the start image. The mapping between
floor points and retina pixels comes from the default ``OmniCamera`` and ``Retina``, the same
ones the exploration used. Bricks stand up from the floor, so this baseline smears their upper
parts; it is what "knowing the geometry" buys without learning. It reads the camera's and the
robot's true geometry, so it is an evaluation baseline, never a model the robot could learn.
"""

from __future__ import annotations

import math

import numpy as np


class FlatWorldEgoMotion:
    """The "ideal ego-motion of a flat world" baseline predictor for retina images.

    Args:
        camera: the omnidirectional camera (default ``OmniCamera()``).
        retina: the retina processing (default ``Retina(camera)``).
        max_range_m: floor points up to this distance are sampled to build the mapping.
    """

    def __init__(self, camera=None, retina=None, max_range_m: float = 6.0) -> None:
        from scipy.spatial import cKDTree

        from anticipation.sensing.retina import Retina
        from anticipation.world.omnicam import OmniCamera
        from anticipation.world.scene import Pose

        self.camera = camera if camera is not None else OmniCamera()
        self.retina = retina if retina is not None else Retina(self.camera)
        self._origin = Pose(0.0, 0.0, 0.0)
        radii = np.geomspace(0.02, max_range_m, 500)
        angles = np.linspace(-math.pi, math.pi, 1440, endpoint=False)
        rr, aa = np.meshgrid(radii, angles, indexing="ij")
        floor = np.stack([rr.ravel() * np.cos(aa.ravel()), rr.ravel() * np.sin(aa.ravel())], 1)
        rc = self._to_retina(floor)
        ok = np.isfinite(rc).all(axis=1)
        tree = cKDTree(rc[ok])
        grid = np.stack(np.meshgrid(np.arange(40), np.arange(40), indexing="ij"), -1).reshape(-1, 2)
        dist, idx = tree.query(grid.astype(np.float64))
        self._valid = dist < 0.75  # pixel centres with a floor point (inside the mirror's disk)
        self._floor = floor[ok][idx]  # (1600, 2) floor point of each retina pixel, robot frame
        self._cache: dict[tuple[float, float], np.ndarray] = {}

    def _to_retina(self, floor_xy: np.ndarray) -> np.ndarray:
        pts = np.concatenate([floor_xy, np.zeros((floor_xy.shape[0], 1))], axis=1)
        uv = self.camera.project(pts, self._origin)
        return self.retina.to_retina(uv)

    def _source_coords(self, vl: float, vr: float) -> np.ndarray:
        key = (float(vl), float(vr))
        if key not in self._cache:
            from anticipation.world.robot import arc

            p = arc(self._origin, vl, vr, 2.0)
            c, s = math.cos(p.heading), math.sin(p.heading)
            new = self._floor
            old = np.stack(
                [p.x + c * new[:, 0] - s * new[:, 1], p.y + s * new[:, 0] + c * new[:, 1]], 1
            )
            self._cache[key] = self._to_retina(old)
        return self._cache[key]

    def source_in_view(self, vl: float, vr: float) -> np.ndarray:
        """Which pixels of the next image show floor that the start image showed, bool (40, 40).

        A pixel whose floor point lay outside the start image (beyond its border or outside
        the mirror's disk) shows content that *enters the view* with the movement: no predictor
        that sees only the start image can know it. Evaluation only (it reads the true
        geometry); the flat-world approximation is exact for the floor and for a brick's foot.
        """
        if vl == 0 and vr == 0:
            return self._valid.reshape(40, 40).copy()
        src = self._source_coords(vl, vr)
        ok = self._valid & np.isfinite(src).all(axis=1)
        inside = ok & (src >= -0.5).all(axis=1) & (src <= 39.5).all(axis=1)
        return inside.reshape(40, 40)

    def predict(self, images: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """Shift images (B, 40, 40) by the ego-motion of commands (B, 2) mm/s -> (B, 40, 40)."""
        from scipy.ndimage import map_coordinates

        out = np.array(images, dtype=np.float32, copy=True)
        for b, (img, (vl, vr)) in enumerate(zip(images, commands, strict=True)):
            if vl == 0 and vr == 0:
                continue  # no movement: the image is unchanged (exactly, not resampled)
            src = self._source_coords(vl, vr)
            ok = self._valid & np.isfinite(src).all(axis=1)
            vals = map_coordinates(
                img.astype(np.float64), src[ok].T, order=1, mode="constant", cval=0.0
            )
            flat = out[b].reshape(-1)
            flat[ok] = vals
        return out
