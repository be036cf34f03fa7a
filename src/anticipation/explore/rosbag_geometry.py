"""Camera geometry of a real omnidirectional camera, for ``import-bag``.

The simulator's camera (:class:`~anticipation.world.omnicam.OmniCamera`) renders 240 x 240
frames with the mirror in the middle; a real camera gives, say, 480 x 640 frames with the mirror
wherever the lens put it. What the sensing needs to know about such frames (P1 §3.2, P2 §2.4):

* ``center_px``: the image of the mirror axis ``(u, v)`` = (column, row), pixel-index
  coordinates (pixel ``(row i, col j)`` has its centre at ``(j, i)``);
* ``mirror_radius_px``: the radius of the mirror's rim in the image: pixels farther from the
  centre see no world (for P2's sectors, the "farthest visible pixel" is taken inside it);
* ``robot_center_px``: where the floor point under the robot's rotation axis lands (P1 §2 "the
  center of the robot is identified"); default: the mirror centre;
* ``radial_range_px``: the camera radius that P1's retina maps to its edge (``r_max`` of
  :class:`~anticipation.sensing.retina.Retina`); default: the simulated camera's ratio
  ``r_max / rim`` (65.6 / 116.6 px = 0.5625) times ``mirror_radius_px``.

:class:`CameraGeometry` holds them, reads and writes the calibration file (JSON), checks them
against the first image of a recording (:meth:`CameraGeometry.check`), and builds the sensing.
:mod:`~anticipation.explore.rosbag_mirror` estimates the centre and rim radius from the mean of a
few frames (the rim is visible as the edge of the bright disc; ``anticipation
calibrate-mirror``).
"""

from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.errors import ImportBagError

__all__ = ["CameraGeometry", "simulated_geometry", "SIM_IMAGE_SIZE"]

SIM_IMAGE_SIZE = (240, 240)
"""``(height, width)`` of the simulated camera's frames: without a geometry, only these import."""

_FILE_KEYS = {"image_size", "center_px", "mirror_radius_px", "robot_center_px", "radial_range_px"}
_INFO_KEYS = {"estimate", "note"}  # informational keys the estimator writes; not read back


@functools.cache
def _radial_ratio() -> float:
    """The simulated camera's ``r_max / rim radius`` (the default retina's share of the mirror)."""
    from anticipation.sensing.retina import Retina

    retina = Retina()
    cam = retina.camera
    return float(retina.max_radius_px / cam.radius_px(math.radians(cam.max_view_deg)))


@dataclass(frozen=True)
class CameraGeometry:
    """Where the mirror is in a camera's frames (module docstring).

    Attributes:
        center_px: ``(u, v)`` of the mirror axis (px).
        mirror_radius_px: radius of the mirror's rim (px), > 0.
        robot_center_px: ``(u, v)`` of the robot's centre (px); ``None``: ``center_px``.
        radial_range_px: the retina's ``r_max`` (px), in ``(0, mirror_radius_px]``; ``None``:
            0.5625 x ``mirror_radius_px`` (the simulated camera's share).
        image_size: ``(height, width)`` the geometry was measured on (px); ``None``: any size
            that holds it (checked against the first image).
        source: where the numbers come from (for the metadata), e.g. a file name.
    """

    center_px: tuple[float, float]
    mirror_radius_px: float
    robot_center_px: tuple[float, float] | None = None
    radial_range_px: float | None = None
    image_size: tuple[int, int] | None = None
    source: str = "options"

    @property
    def robot(self) -> tuple[float, float]:
        """The robot's centre ``(u, v)`` with its default filled in."""
        return self.center_px if self.robot_center_px is None else self.robot_center_px

    @property
    def radial_range(self) -> float:
        """The retina's ``r_max`` (px) with its default filled in."""
        if self.radial_range_px is not None:
            return float(self.radial_range_px)
        return _radial_ratio() * self.mirror_radius_px

    @classmethod
    def from_file(cls, path: str | os.PathLike, **overrides: Any) -> CameraGeometry:
        """Read a calibration file (JSON, the keys of :meth:`to_dict`); ``overrides`` win.

        Raises:
            ImportBagError: unreadable file, unknown keys, or values of the wrong kind.
        """
        path = Path(path)
        try:
            data = json.loads(path.read_text("utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ImportBagError(f"{path}: not a readable camera calibration file ({exc})") from exc
        if not isinstance(data, dict):
            raise ImportBagError(f"{path}: a camera calibration file holds a JSON object")
        unknown = sorted(set(data) - _FILE_KEYS - _INFO_KEYS)
        if unknown:
            raise ImportBagError(
                f"{path}: unknown keys {unknown}; allowed: {sorted(_FILE_KEYS | _INFO_KEYS)}"
            )
        fields = {k: data[k] for k in _FILE_KEYS if k in data}
        fields.update({k: v for k, v in overrides.items() if v is not None})
        if "center_px" not in fields or "mirror_radius_px" not in fields:
            raise ImportBagError(
                f"{path}: 'center_px' and 'mirror_radius_px' are required (give them in the "
                "file or as --center and --mirror-radius)"
            )
        return cls.build(source=str(path), **fields)

    @classmethod
    def build(cls, *, source: str = "options", **fields: Any) -> CameraGeometry:
        """Validate loose values (lists, numbers) into a geometry; names the bad field."""

        def num(name: str, value: Any) -> float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ImportBagError(f"{source}: {name!r} = {value!r}; allowed: a number (px)")
            if not math.isfinite(value) or value <= 0:
                raise ImportBagError(f"{source}: {name!r} = {value!r}; allowed: a number > 0 px")
            return float(value)

        def pair(name: str, value: Any, kind=float) -> tuple:
            ok = isinstance(value, list | tuple) and len(value) == 2
            ok = ok and all(
                not isinstance(v, bool)
                and isinstance(v, int | float)
                and math.isfinite(v)
                and (kind is float or (v == int(v) and v >= 1))
                for v in value
            )
            if not ok:
                what = "two integers >= 1 [height, width]" if kind is int else "two numbers [u, v]"
                raise ImportBagError(f"{source}: {name!r} = {value!r}; allowed: {what}")
            return (kind(value[0]), kind(value[1]))

        unknown = sorted(set(fields) - _FILE_KEYS)
        if unknown:
            raise ImportBagError(f"{source}: unknown geometry fields {unknown}")
        rc = fields.get("robot_center_px")
        rr = fields.get("radial_range_px")
        size = fields.get("image_size")
        return cls(
            center_px=pair("center_px", fields["center_px"]),
            mirror_radius_px=num("mirror_radius_px", fields["mirror_radius_px"]),
            robot_center_px=None if rc is None else pair("robot_center_px", rc),
            radial_range_px=None if rr is None else num("radial_range_px", rr),
            image_size=None if size is None else pair("image_size", size, int),
            source=source,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the file's keys with the defaults filled in, plus ``source``."""
        d = asdict(self)
        d["robot_center_px"] = list(self.robot)
        d["radial_range_px"] = self.radial_range
        d["center_px"] = list(self.center_px)
        d["image_size"] = None if self.image_size is None else list(self.image_size)
        return d

    def check(self, shape: tuple[int, ...], where: str) -> None:
        """Check the geometry against a first image of ``shape`` ``(H, W[, C])``.

        Raises:
            ImportBagError: another image size than the calibration's, the mirror or robot centre
                outside the image, the robot centre outside the mirror, or a radial range beyond
                the rim; the message names the value and what would fit.
        """
        h, w = int(shape[0]), int(shape[1])
        hint = "; `anticipation calibrate-mirror` estimates the mirror's centre and radius"
        if self.image_size is not None and tuple(self.image_size) != (h, w):
            raise ImportBagError(
                f"{where}: the first image is {h} x {w} (height x width) but the camera "
                f"geometry ({self.source}) was measured on {self.image_size[0]} x "
                f"{self.image_size[1]}; calibrate this camera setting{hint}"
            )
        for name, (u, v) in (("center_px", self.center_px), ("robot_center_px", self.robot)):
            if not (0 <= u <= w - 1 and 0 <= v <= h - 1):
                raise ImportBagError(
                    f"{where}: camera geometry {name} = ({u:g}, {v:g}) lies outside the first "
                    f"image ({w} x {h} px, u in [0, {w - 1}], v in [0, {h - 1}]){hint}"
                )
        u0, v0 = self.center_px
        ur, vr = self.robot
        if math.hypot(ur - u0, vr - v0) >= self.mirror_radius_px:
            raise ImportBagError(
                f"{where}: robot_center_px = ({ur:g}, {vr:g}) lies outside the mirror (radius "
                f"{self.mirror_radius_px:g} px about ({u0:g}, {v0:g})){hint}"
            )
        if self.mirror_radius_px > math.hypot(h, w):
            raise ImportBagError(
                f"{where}: mirror_radius_px = {self.mirror_radius_px:g} is larger than the "
                f"{w} x {h} image's diagonal{hint}"
            )
        if self.radial_range > self.mirror_radius_px:
            raise ImportBagError(
                f"{where}: radial_range_px = {self.radial_range:g} reaches beyond the mirror's "
                f"rim ({self.mirror_radius_px:g} px); allowed: (0, {self.mirror_radius_px:g}]"
            )

    def disc(self, shape: tuple[int, int]) -> np.ndarray:
        """Boolean ``(H, W)``: the pixels inside the mirror's rim."""
        h, w = shape
        vv, uu = np.mgrid[0:h, 0:w]
        u0, v0 = self.center_px
        return np.hypot(uu - u0, vv - v0) <= self.mirror_radius_px

    def sensor(self, kind: str, shape: tuple[int, int]):
        """The sensing for frames of ``shape`` ``(H, W)``: a ``Retina`` or a ``SectorSensor``."""
        if kind == "retina":
            from anticipation.sensing.retina import Retina

            return Retina(
                image_size=shape,
                center_px=self.center_px,
                robot_center_px=self.robot,
                max_radius_px=self.radial_range,
            )
        from anticipation.sensing.sectors import SectorSensor

        return SectorSensor(image_size=shape, robot_center_px=self.robot, visible=self.disc(shape))


def simulated_geometry(kind: str) -> tuple[CameraGeometry, Any]:
    """The simulator's camera for ``kind`` (P1's for the retina, P2's for sectors), and its sensing.

    Used when a recording's frames are 240 x 240 and no geometry is given (e.g. a bag of rendered
    frames): the same sensing as the simulated protocols.
    """
    if kind == "retina":
        from anticipation.sensing.retina import Retina

        sensor = Retina()
        cam = sensor.camera
        radial = sensor.max_radius_px
    else:
        from anticipation.sensing.sectors import p2_sensor

        sensor = p2_sensor()
        cam = sensor.camera
        radial = None
    geo = CameraGeometry(
        center_px=tuple(float(x) for x in cam.center_px),
        mirror_radius_px=float(cam.radius_px(math.radians(cam.max_view_deg))),
        robot_center_px=tuple(float(x) for x in cam.robot_center_px),
        radial_range_px=None if radial is None else float(radial),
        image_size=tuple(cam.image_size),
        source="the simulated camera (240 x 240 frames, no geometry given)",
    )
    return geo, sensor
