"""``PioneerWorld``: a scene, the Pioneer 2-AT moving in it, and its omnidirectional camera.

This is the simulated stand-in for the real robot of P1 and P2: :meth:`PioneerWorld.step`
executes one wheel-speed command for an interval (2 s by default; speed noise and contact as
in :func:`anticipation.world.robot.move`) and :meth:`PioneerWorld.observe` takes a picture.

All randomness (speed noise, camera noise) comes from the world's own generator, built once
from ``seed``; the same seed and the same calls give the same poses and images.

A typical loop (P1 §3.1)::

    world = PioneerWorld(load_shipped("p1-train/train-1"), seed=0)
    image = world.observe()                     # uint8 (H, W, 3)
    for vl, vr in commands:                     # mm/s
        result = world.step(vl, vr)             # MoveResult: pose, executed speeds, contact
        image = world.observe()
"""

from __future__ import annotations

import math

import numpy as np

from anticipation._seeding import SeedLike, resolve_rng
from anticipation.errors import ConfigError, SceneError
from anticipation.world.robot import INTERVAL_S, MoveResult, move, overlap
from anticipation.world.scene import Pose, Scene


class PioneerWorld:
    """The simulated Pioneer world: scene + robot + camera.

    Args:
        scene: the scene; the robot starts at ``scene.robot``.
        camera: an object with ``render(scene, pose, rng) -> uint8 (H, W, 3)``; ``None`` uses
            :class:`anticipation.world.omnicam.OmniCamera` with its defaults.
        seed: int, ``numpy.random.Generator`` or ``None`` (fresh entropy): the source of the
            speed noise and of the camera's noise.
        speed_noise_mm_s: bound of the wheel-speed noise (mm/s, P1 §5: about +-6 mm/s; the
            distribution is described in :mod:`anticipation.world.robot`). 0 disables it.

    Attributes:
        scene: the scene.
        camera: the camera.
        rng: the world's generator (speed noise first, then camera noise, in call order).
    """

    def __init__(
        self,
        scene: Scene,
        camera=None,
        seed: SeedLike = None,
        speed_noise_mm_s: float = 6.0,
    ) -> None:
        if not (math.isfinite(speed_noise_mm_s) and speed_noise_mm_s >= 0):
            raise ConfigError(
                f"PioneerWorld: speed_noise_mm_s = {speed_noise_mm_s!r}; allowed: a finite "
                "number >= 0 (mm/s)"
            )
        if camera is None:
            from anticipation.world.omnicam import OmniCamera  # lazily: a heavier module

            camera = OmniCamera()
        if not callable(getattr(camera, "render", None)):
            raise ConfigError(
                f"PioneerWorld: camera = {camera!r} has no render(scene, pose, rng) method"
            )
        self.scene = scene
        self.camera = camera
        self.speed_noise_mm_s = float(speed_noise_mm_s)
        self.rng = resolve_rng(seed)
        self._pose = scene.robot

    @property
    def pose(self) -> Pose:
        """The robot's true pose. Ground truth for evaluation only.

        Nothing that learns or mentally simulates may read it (docs/INTERFACES.md: models see
        observations and motor commands only); experiments use it to score judgments.
        """
        return self._pose

    def reset(self, pose: Pose | None = None) -> Pose:
        """Put the robot at ``pose`` (default: the scene's start pose) and return that pose.

        The generator is not reseeded (a new episode continues the random stream).

        Raises:
            SceneError: the footprint at ``pose`` overlaps a brick or leaves the border.
        """
        pose = self.scene.robot if pose is None else pose
        what = overlap(self.scene, pose)
        if what is not None:
            raise SceneError(
                f"PioneerWorld.reset: pose ({pose.x:g}, {pose.y:g}, {pose.heading:g} rad) "
                f"overlaps {what}; allowed: a pose clear of the bricks and inside the border"
            )
        self._pose = pose
        return pose

    def step(self, vl: float, vr: float, dt: float = INTERVAL_S) -> MoveResult:
        """Drive the wheel speeds ``(vl, vr)`` (mm/s) for ``dt`` s (default 2 s).

        Returns:
            The :class:`~anticipation.world.robot.MoveResult`; the robot stops at a contact.
        """
        result = move(
            self.scene, self._pose, vl, vr, dt, rng=self.rng, noise_mm_s=self.speed_noise_mm_s
        )
        self._pose = result.pose
        return result

    def observe(self) -> np.ndarray:
        """The camera's image at the current pose, uint8 ``(H, W, 3)``."""
        image = self.camera.render(self.scene, self._pose, self.rng)
        image = np.asarray(image)
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[-1] != 3:
            raise ConfigError(
                f"PioneerWorld.observe: the camera returned {image.dtype} {image.shape}; "
                "allowed: uint8 (H, W, 3)"
            )
        return image
