"""Pictures of closed-loop runs (``act.pass``, ``act.goal``, ``anticipation drive``).

* :func:`side_by_side`: per executed command, the true camera view beside the mental image
  that chose it (P1 Fig. 12's drawing, or P2's sector bars with the goal), for a GIF written
  with ``_p1_judgments.save_gif``;
* :func:`trajectory_figure`: the top view of one or more runs (bricks, path, footprints,
  contacts).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.p1 import _judgments as J

PANEL = 320
"""Side of each GIF panel (px)."""


def _fit(rgb: np.ndarray) -> np.ndarray:
    """Nearest-neighbour resize of an image to ``PANEL x PANEL`` (RGB)."""
    a = np.asarray(rgb)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    rows = np.linspace(0, a.shape[0] - 1, PANEL).round().astype(int)
    cols = np.linspace(0, a.shape[1] - 1, PANEL).round().astype(int)
    return a[rows][:, cols].astype(np.uint8)


def sector_bars(values: np.ndarray, sector: int, target: float, top: float = 120.0) -> np.ndarray:
    """P2's 10 sector values as bars (goal sector red, the target as a blue line), RGB."""
    img = np.full((PANEL, PANEL, 3), 255, np.uint8)
    w = PANEL // 10
    for k, v in enumerate(np.asarray(values, dtype=float)):
        h = int(np.clip(v / top, 0, 1) * (PANEL - 10))
        img[PANEL - h :, k * w + 3 : (k + 1) * w - 3] = (200, 40, 40) if k == sector else (90,) * 3
    y = PANEL - int(np.clip(target / top, 0, 1) * (PANEL - 10))
    img[max(y - 1, 0) : y + 2, sector * w : (sector + 1) * w] = (30, 60, 220)
    return img


def side_by_side(
    frames: list[tuple[Any, Any, Any]],
    center: tuple[float, float] | None = None,
    goal: tuple[int, float] | None = None,
) -> list[np.ndarray]:
    """GIF frames: camera view (left) beside the mental observation that chose the command.

    Args:
        frames: ``Episode.frames``: ``(rgb, mental, readings)``; ``mental`` ``None`` where no
            simulation chose the command (open loop beyond the plan, the final view).
        center: the retina's robot centre (pass task: mental images are retina images).
        goal: ``(sector, target)`` (goal task: mental observations are sector vectors).
    """
    out = []
    for rgb, mental, reading in frames:
        if mental is None:
            right = np.full((PANEL, PANEL, 3), 235, np.uint8)
        elif goal is not None:
            right = sector_bars(mental, goal[0], goal[1])
        else:
            right = _fit(J.annotate(mental, center, reading))
        out.append(np.concatenate([_fit(rgb), np.full((PANEL, 6, 3), 255, np.uint8), right], 1))
    return out


def trajectory_figure(scenes: list[Any], runs: list[dict[str, Any]], titles: list[str]) -> Any:
    """A matplotlib figure: one top view per run (bricks, path, start/end footprints, contacts)."""
    from anticipation.experiments.p2 import pyplot
    from anticipation.world.robot import robot_polygon
    from anticipation.world.scene import Pose, brick_polygons

    plt = pyplot()
    n = len(runs)
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 3.0 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, scene, run, title in zip(axes.ravel(), scenes, runs, titles, strict=False):
        ax.axis("on")
        for poly in brick_polygons(scene.bricks):
            ax.fill(poly[:, 0], poly[:, 1], color="firebrick")
        path = np.asarray(run["path"])
        ax.plot(path[:, 0], path[:, 1], "-", color="navy", lw=1.2)
        for pose, colour in ((path[0], "green"), (path[-1], "navy")):
            fp = robot_polygon(Pose(*map(float, pose)))
            ax.plot(*np.vstack([fp, fp[:1]]).T, color=colour, lw=0.8)
        for c in run.get("contacts", []):
            p = path[min(c["step"], len(path) - 1)]
            ax.plot(p[0], p[1], "x", color="red", ms=8)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=7)
        ax.tick_params(labelsize=6)
    fig.tight_layout()
    return fig
