from __future__ import annotations

import numpy as np

from anticipation.cli import main
from anticipation.world.scene import p2_circle_scene, save_scene


def test_show_writes_a_png(tmp_path, capsys):
    scene_path = save_scene(p2_circle_scene(), tmp_path / "circle.yaml")
    out = tmp_path / "circle.png"
    assert main(["show", str(scene_path), "--out", str(out)]) == 0
    import imageio.v3 as iio

    img = iio.imread(out)
    assert img.ndim == 3 and img.shape[1] > img.shape[0] > 300
    assert np.asarray(img).std() > 10
    assert str(out) in capsys.readouterr().out


def test_show_rejects_a_non_png_output(tmp_path, capsys):
    scene_path = save_scene(p2_circle_scene(), tmp_path / "circle.yaml")
    assert main(["show", str(scene_path), "--out", str(tmp_path / "x.jpg")]) == 2
    assert "allowed: a path ending in .png" in capsys.readouterr().err


def test_show_reports_a_missing_scene(tmp_path, capsys):
    assert main(["show", str(tmp_path / "missing.yaml")]) == 2
    assert "cannot read the scene file" in capsys.readouterr().err


def test_show_with_p2_camera_differs_from_the_default(tmp_path):
    import imageio.v3 as iio

    scene_path = save_scene(p2_circle_scene(), tmp_path / "circle.yaml")
    a, b = tmp_path / "p1.png", tmp_path / "p2.png"
    assert main(["show", str(scene_path), "--out", str(a)]) == 0
    assert main(["show", str(scene_path), "--out", str(b), "--camera", "p2"]) == 0
    ia, ib = iio.imread(a), iio.imread(b)
    assert ia.shape == ib.shape and np.abs(ia.astype(int) - ib.astype(int)).mean() > 1
