"""``show``'s figure keeps every title and label inside the image (issue 19: titles were cut)."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np

from anticipation.cli.world import show_figure
from anticipation.world.scene import load_scene, shipped_scene_paths


def test_nothing_is_cut_at_the_image_border(tmp_path):
    scene = load_scene(shipped_scene_paths("p1-train")[0])
    path = show_figure(scene, tmp_path / "view.png", seed=0)
    image = iio.imread(path)[..., :3].astype(int)
    border = np.concatenate(
        [
            image[:2].reshape(-1, 3),
            image[-2:].reshape(-1, 3),
            image[:, :2].reshape(-1, 3),
            image[:, -2:].reshape(-1, 3),
        ]
    )
    assert (border >= 250).all(), "text or drawing reaches the image border: something is cut"
