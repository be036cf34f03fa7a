"""Commands of the ``world`` area: ``anticipation show SCENE.yaml [--out PNG]``.

``show`` renders what the robot sees in a scene and what its sensing makes of it, beside a top
view of the scene (the README's "The other commands"):

1. the omnidirectional RGB image (mirror reversed, forward up) with P2's 10 sectors and each
   sector's distance to the nearest obstacle drawn as an arc (P2 §2.4);
2. P1's 40 x 40 retina (§3.2) with the robot's centre (small circle) and the three frontal
   sectors' distances as circle segments (as in P1 Fig. 12);
3. a top view: bricks, the border, the robot's footprint, heading and camera viewpoint.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from anticipation.cli import _checks as C
from anticipation.errors import ConfigError


def _arc(ax, center_xy, radius, b0, b1, **kw) -> None:
    """Draw an arc in image coordinates (x right, y down) over robot bearings b0..b1 (deg)."""
    b = np.radians(np.linspace(b0, b1, 30))
    ax.plot(center_xy[0] + radius * np.sin(b), center_xy[1] - radius * np.cos(b), **kw)


def show_figure(scene, out: str | Path, seed: int = 0, camera=None) -> Path:
    """Write the ``show`` picture of ``scene`` to ``out`` (PNG, atomically) and return the path.

    Args:
        scene: the :class:`~anticipation.world.scene.Scene` (robot at its own pose).
        out: output PNG path.
        seed: seed of the camera noise.
        camera: the camera, default ``OmniCamera()``.
    """
    import matplotlib

    from anticipation._atomic import atomic_path

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse, Polygon

    from anticipation.sensing.retina import FRONTAL_SECTOR_DEG, Retina, frontal_sectors
    from anticipation.sensing.sectors import N_SECTORS, SectorSensor
    from anticipation.world.omnicam import OmniCamera
    from anticipation.world.robot import robot_polygon
    from anticipation.world.scene import brick_polygons

    camera = OmniCamera() if camera is None else camera
    rng = np.random.default_rng(seed)
    rgb = camera.render(scene, scene.robot, rng)
    retina = Retina(camera)
    ret = retina.process(rgb)
    sensor = SectorSensor(camera)
    sectors = sensor.process(rgb)
    front3 = frontal_sectors(ret, retina.robot_center)

    fig, axes = plt.subplots(1, 3, figsize=(15, 5.2))
    ax = axes[0]
    ax.imshow(rgb)
    rc_row, rc_col = sensor.robot_center
    step = 360.0 / N_SECTORS
    for k in range(N_SECTORS):
        b = -step * k
        e = math.radians(b - step / 2)  # the sector's boundary (clockwise side)
        ax.plot(
            [rc_col, rc_col + 115 * math.sin(e)],
            [rc_row, rc_row - 115 * math.cos(e)],
            color="yellow",
            lw=0.6,
            alpha=0.7,
        )
        _arc(ax, (rc_col, rc_row), sectors[k], b - step / 2, b + step / 2, color="cyan", lw=1.6)
        t = math.radians(b)
        ax.text(
            rc_col + 108 * math.sin(t),
            rc_row - 108 * math.cos(t),
            f"{k}:{sectors[k]:.0f}",
            color="white",
            fontsize=7,
            ha="center",
            va="center",
        )
    ax.plot([rc_col], [rc_row], "o", mfc="none", mec="cyan", ms=5)
    ax.set_title("camera image (mirror reversed, forward up)\nP2 sectors: k: distance (px)")
    ax.set_axis_off()

    ax = axes[1]
    ax.imshow(ret, cmap="gray_r", vmin=0.0, vmax=1.0)
    r0, c0 = retina.robot_center
    ax.plot([c0], [r0], "o", mfc="none", mec="tab:blue", ms=6)
    half = FRONTAL_SECTOR_DEG / 2
    for (b0, b1), d in zip(
        ((half, 3 * half), (-half, half), (-3 * half, -half)), front3, strict=True
    ):  # left, front, right: the robot's left is the image's right
        _arc(ax, (c0, r0), d, b0, b1, color="tab:red", lw=2)
        t = math.radians((b0 + b1) / 2)
        ax.text(
            c0 + min(d + 2.5, 17.0) * math.sin(t),
            r0 - min(d + 2.5, 17.0) * math.cos(t),
            f"{d:.1f}",
            color="tab:red",
            fontsize=8,
            ha="center",
            va="center",
        )
    ax.set_title(
        "P1 retina 40 x 40 (1 = obstacle)\nfrontal sectors L/F/R = "
        + " / ".join(f"{d:.1f}" for d in front3)
        + " px"
    )
    ax.set_xlim(-0.5, ret.shape[1] - 0.5)
    ax.set_ylim(ret.shape[0] - 0.5, -0.5)

    ax = axes[2]
    for poly in brick_polygons(scene.bricks):
        ax.add_patch(Polygon(poly, closed=True, fc="firebrick", ec="k", lw=0.5))
    if scene.border is not None:
        ax.add_patch(
            Ellipse((0, 0), 2 * scene.border.a, 2 * scene.border.b, fc="none", ec="grey", lw=1.5)
        )
    p = scene.robot
    ax.add_patch(Polygon(robot_polygon(p), closed=True, fc="lightgrey", ec="k", lw=0.8))
    ax.arrow(
        p.x, p.y, 0.25 * math.cos(p.heading), 0.25 * math.sin(p.heading), width=0.012, color="k"
    )
    vp = camera.viewpoint(p)
    ax.plot([vp[0]], [vp[1]], "o", color="tab:blue", ms=4, label="camera viewpoint")
    ax.plot([p.x], [p.y], "+", color="k", ms=8, label="rotation axis")
    pts = [(p.x, p.y)] + [(b.x, b.y) for b in scene.bricks]
    if scene.border is not None:
        pts += [(-scene.border.a, -scene.border.b), (scene.border.a, scene.border.b)]
    arr = np.array(pts)
    lo, hi = arr.min(0) - 0.5, arr.max(0) + 0.5
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"top view: {scene.name}" + (f" ({scene.label})" if scene.label else ""))
    # room for the two-line titles and the sector labels drawn beyond the camera image
    fig.tight_layout(rect=(0.0, 0.04, 1.0, 0.95))
    out = Path(out)
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return out


def _show(args: argparse.Namespace) -> int:
    from anticipation.world.scene import load_scene

    scene = load_scene(args.scene)
    out = Path(args.out) if args.out else Path(args.scene).with_suffix(".png").name
    if Path(out).suffix.lower() != ".png":
        raise ConfigError(f"show: --out {str(out)!r}; allowed: a path ending in .png")
    C.check_out(out, "file", force=True)
    camera = None
    if args.camera == "p2":
        from anticipation.world.omnicam import p2_camera

        camera = p2_camera()
    path = show_figure(scene, out, seed=args.seed, camera=camera)
    print(path)
    return 0


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add this area's commands to the top-level, ``train`` and ``judge`` sub-parsers."""
    show = commands.add_parser(
        "show",
        help="render a scene: omni image, P1 retina, P2 sectors and a top view",
        description="Render SCENE.yaml as the robot sees it (omnidirectional image with P2's "
        "10 sector distances, P1's 40 x 40 retina with the frontal sectors) beside a top view.",
    )
    show.add_argument("scene", help="scene YAML file (format: docs/scenes.md in the repository)")
    show.add_argument(
        "--out",
        help="output PNG, replaced if it exists (default: the scene's name with .png, here)",
    )
    C.add_seed(show, "seed of the camera noise")
    show.add_argument(
        "--camera",
        choices=("p1", "p2"),
        default="p1",
        help="p1: the default camera (P1, P3); p2: P2's camera (viewpoint 0.70 m, the one P2's "
        "sector models are trained with); default p1",
    )
    show.set_defaults(handler=_show)
