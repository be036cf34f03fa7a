"""The test scenes of P1's judgments, observed: rendered by the world, seen by the retina.

P1's judgment experiments (Figs. 9-17) judge the shipped test scenes from their *camera
images*: each scene is rendered by ``PioneerWorld`` at the robot's pose and processed by the
``Retina``; the scene files' ground truth (``label``, ``distance_m``) is kept beside the images
only to score the verdicts afterwards.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext, stable_hash


@dataclass(frozen=True)
class SceneImages:
    """The test scenes of one group, observed: names, ground truth, retina images.

    Attributes:
        names: scene names, sorted as the paper numbers them.
        images: float32 ``(S, 40, 40)`` retina images of the camera frames.
        labels: ground-truth labels (evaluation only).
        distances_m: ground-truth distances (evaluation only; ``nan`` where absent).
        center: the retina's robot centre ``(row, col)``.
    """

    names: list[str]
    images: np.ndarray
    labels: list[str | None]
    distances_m: np.ndarray
    center: tuple[float, float]


def observe_group(ctx: RunContext, group: str) -> SceneImages:
    """Render and process every shipped scene of ``group`` (cached as an artifact).

    The camera noise of each scene's frame is seeded from the run's seed and the scene's name.
    """
    from anticipation.world.scene import load_scene, shipped_scene_paths

    paths = sorted(shipped_scene_paths(group), key=lambda p: _natural_key(p.stem))
    names = [load_scene(p).name for p in paths]

    def build(tmp: Path) -> None:
        from anticipation.sensing.retina import Retina
        from anticipation.world.pioneer import PioneerWorld

        imgs, labels, dist = [], [], []
        retina = None
        for p in paths:
            scene = load_scene(p)
            world = PioneerWorld(scene, seed=ctx.seed_for("p1.scene", scene.name))
            if retina is None:
                retina = Retina(world.camera) if hasattr(world, "camera") else Retina()
            imgs.append(retina.process(world.observe()))
            labels.append(scene.label or "")
            dist.append(np.nan if scene.distance_m is None else scene.distance_m)
        np.savez(
            tmp / "scenes.npz",
            images=np.stack(imgs).astype(np.float32),
            labels=np.array(labels),
            distances_m=np.array(dist, dtype=np.float64),
            center=np.array(retina.robot_center),
        )

    contents = stable_hash([p.read_text("utf-8") for p in paths])
    art = ctx.artifact(
        "p1-scene-images", {"group": group, "scenes": names, "contents": contents}, build
    )
    data = np.load(art / "scenes.npz")
    return SceneImages(
        names=names,
        images=data["images"],
        labels=[str(v) or None for v in data["labels"]],
        distances_m=data["distances_m"],
        center=(float(data["center"][0]), float(data["center"][1])),
    )


def _natural_key(text: str) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+(?:\.\d+)?)", text)]
