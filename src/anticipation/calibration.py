"""Calibration of camera and retina: what P1's pixel numbers mean in centimetres and motion.

P1 states its judgment rules in retina pixels (§4.1: stop at 7 px; §4.2: dead end at 6 px in
front or 8 px in all three sectors, turn at 7 and 8-11 px, passage at 20 px) and accepts that a
pixel may move by at most the forward model's 5 px window radius per step (§3.3). This module
measures, for a camera and a retina:

* :func:`distance_table`: a lying NF brick straight ahead at known distances (cm, from the
  robot's front to the brick's near face) and the front-sector distance (retina px) that the
  whole pipeline reports (render, :class:`~anticipation.sensing.retina.Retina`,
  :func:`~anticipation.sensing.retina.frontal_sectors`), beside the geometric prediction (the
  brick's near bottom edge projected, :meth:`OmniCamera.project`, and mapped by the r² law);
* :func:`threshold_meanings`: the distance at which each of P1's thresholds is reached, read
  off the rendered table (the smallest distance whose reading exceeds the threshold);
* :func:`step_motion`: for every command of P1's velocity set (§3.1) the image motion (retina px)
  of the visible floor points during one 2 s interval: median, 90th percentile and maximum;
* :func:`calibrate` and :func:`write_calibration`: all of it as a JSON file and a figure.

Run ``python -m anticipation.calibration --out docs`` to regenerate ``docs/calibration
.json`` and ``docs/calibration.png``.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from anticipation._atomic import atomic_path, write_text_atomic
from anticipation.sensing.retina import Retina, frontal_sectors
from anticipation.world.omnicam import OmniCamera
from anticipation.world.robot import INTERVAL_S, PIONEER_LENGTH, arc
from anticipation.world.scene import NF_ORIENTATIONS, Brick, Pose, Scene

__all__ = [
    "P1_THRESHOLDS_PX",
    "p1_velocity_set",
    "distance_table",
    "threshold_meanings",
    "step_motion",
    "calibrate",
    "write_calibration",
]

P1_THRESHOLDS_PX = (6.0, 7.0, 8.0, 11.0, 20.0)
"""P1's retina-pixel thresholds (§4.1, §4.2)."""

_FRONT_M = PIONEER_LENGTH / 2  # rotation axis to the front bumper (m)


def p1_velocity_set() -> list[tuple[int, int]]:
    """P1 §3.1's exploration commands ``(vL, vR)`` (mm/s), 38 of them.

    ``(20 i, 20 j)`` for ``i, j in -3..3`` with ``|i| + |j| > 0`` and
    ``(i j >= 0 or (|i| < 3 and |j| < 3))`` (no fast turns).
    """
    out = []
    for i in range(-3, 4):
        for j in range(-3, 4):
            if abs(i) + abs(j) > 0 and (i * j >= 0 or (abs(i) < 3 and abs(j) < 3)):
                out.append((20 * i, 20 * j))
    return out


@dataclass(frozen=True)
class DistanceRow:
    """One row of the distance table.

    Attributes:
        distance_cm: from the robot's front to the brick's near face (cm).
        retina_px: front-sector distance reported by the rendered pipeline (retina px).
        geometric_px: retina distance of the brick's near bottom edge, projected (px); the
            bottom edge may be hidden by the robot's body, then the reading is larger.
        bottom_visible: whether that bottom edge is visible in the camera image.
    """

    distance_cm: float
    retina_px: float
    geometric_px: float
    bottom_visible: bool


def _brick_ahead(distance_m: float) -> Scene:
    size = NF_ORIENTATIONS["lying"]
    x = _FRONT_M + distance_m + size[1] / 2
    return Scene("calibration", Pose(0.0, 0.0, 0.0), (Brick(x, 0.0, math.pi / 2, size),))


def distance_table(
    camera: OmniCamera, retina: Retina, distances_cm=None, seed: int = 0
) -> list[DistanceRow]:
    """Front-sector reading (retina px) of a lying NF brick straight ahead at known distances.

    Args:
        camera: the camera (its noise is drawn from ``seed``).
        retina: the retina processing ``camera``'s images.
        distances_cm: distances from the robot's front to the brick (cm); default 0, 2.5, ...
            120.
        seed: seed of the sensor noise.

    Returns:
        One :class:`DistanceRow` per distance, in the given order.
    """
    if distances_cm is None:
        distances_cm = np.arange(0.0, 120.01, 2.5)
    rng = np.random.default_rng(seed)
    rows = []
    center = retina.robot_center
    for d_cm in distances_cm:
        d = float(d_cm) / 100.0
        scene = _brick_ahead(d)
        img = retina.process(camera.render(scene, scene.robot, rng))
        measured = float(frontal_sectors(img, center)[1])
        edge = np.array([[_FRONT_M + d, 0.0, 0.0]])
        uv = camera.project(edge, scene.robot)
        rc = retina.to_retina(uv)[0]
        geom = float(math.hypot(rc[0] - center[0], rc[1] - center[1]))
        rows.append(DistanceRow(float(d_cm), measured, geom, bool(camera.visible(uv)[0])))
    return rows


def threshold_meanings(rows: list[DistanceRow], thresholds=P1_THRESHOLDS_PX) -> dict[str, dict]:
    """Physical meaning of each pixel threshold, from a :func:`distance_table`.

    For each threshold ``t`` the result gives ``first_above_cm``, the smallest tabulated
    distance whose rendered reading is ``> t`` (an obstacle nearer than this reads ``<= t``,
    up to the table's step), and ``geometric_cm``, the distance at which the geometric
    prediction crosses ``t`` (linear interpolation; ``None`` outside the table).
    """
    d = np.array([r.distance_cm for r in rows])
    m = np.array([r.retina_px for r in rows])
    g = np.array([r.geometric_px for r in rows])
    order = np.argsort(d)
    d, m, g = d[order], m[order], g[order]
    out = {}
    for t in thresholds:
        above = np.flatnonzero(m > t)
        first = float(d[above[0]]) if above.size else None
        geo = float(np.interp(t, g, d)) if g[0] <= t <= g[-1] else None
        out[f"{t:g}"] = {"first_above_cm": first, "geometric_cm": geo}
    return out


@dataclass(frozen=True)
class MotionRow:
    """Image motion of one command during one interval (retina px).

    Attributes:
        vl: left wheel speed (mm/s).
        vr: right wheel speed (mm/s).
        median_px: median displacement over the visible floor points of the retina.
        p90_px: 90th percentile.
        max_px: maximum.
        outer_median_px: median over the outer points (retina radius 15-20 px).
    """

    vl: float
    vr: float
    median_px: float
    p90_px: float
    max_px: float
    outer_median_px: float


def _floor_points(camera: OmniCamera, retina: Retina) -> tuple[np.ndarray, np.ndarray]:
    """Floor points (robot at the origin, heading 0) seen by retina pixels within radius 20."""
    n = retina.size
    c = (n - 1) / 2.0
    rr, cc = np.mgrid[0:n, 0:n].astype(float)
    rad = np.hypot(rr - c, cc - c)
    keep = rad <= n / 2.0
    rc = np.stack([rr[keep], cc[keep]], axis=1)
    uv = retina.from_retina(rc)
    vis = camera.visible(uv)
    rc, uv, rad = rc[vis], uv[vis], rad[keep][vis]
    # invert the unified model for these pixels: ray direction in the robot frame
    u0, v0 = camera.center_px
    mx, my = (uv[:, 0] - u0) / camera.gamma, (v0 - uv[:, 1]) / camera.gamma
    m2 = mx**2 + my**2
    eta = (camera.xi + np.sqrt(1.0 + (1.0 - camera.xi**2) * m2)) / (1.0 + m2)
    fwd, left, up = eta * my, eta * mx, camera.xi - eta
    down = up < -1e-9
    t = camera.height_m / -up[down]
    pts = np.stack(
        [camera.offset_m + t * fwd[down], t * left[down], np.zeros(int(down.sum()))], axis=1
    )
    return pts, rad[down]


def step_motion(
    camera: OmniCamera, retina: Retina, commands=None, dt: float = INTERVAL_S
) -> list[MotionRow]:
    """Retina motion of the visible floor under each command during one interval.

    Every retina pixel within the retina's inscribed circle whose ray meets the floor gives a
    world point; the robot moves by the exact arc of the command (:func:`arc`) and the point's
    new retina position is projected; its displacement is the image motion.

    Args:
        camera: the camera.
        retina: the retina.
        commands: ``(vL, vR)`` pairs (mm/s); default :func:`p1_velocity_set`.
        dt: interval (s), default 2.

    Returns:
        One :class:`MotionRow` per command.
    """
    if commands is None:
        commands = p1_velocity_set()
    pts, rad = _floor_points(camera, retina)
    start = Pose(0.0, 0.0, 0.0)
    before = retina.to_retina(camera.project(pts, start))
    outer = (rad >= 15.0) & (rad <= 20.0)
    rows = []
    for vl, vr in commands:
        after = retina.to_retina(camera.project(pts, arc(start, float(vl), float(vr), dt)))
        disp = np.linalg.norm(after - before, axis=1)
        rows.append(
            MotionRow(
                float(vl),
                float(vr),
                float(np.median(disp)),
                float(np.percentile(disp, 90)),
                float(disp.max()),
                float(np.median(disp[outer])) if outer.any() else float("nan"),
            )
        )
    return rows


def calibrate(camera: OmniCamera | None = None, retina: Retina | None = None) -> dict:
    """The whole calibration as a JSON-ready dict: camera, retina, distances, thresholds, motion."""
    camera = OmniCamera() if camera is None else camera
    retina = Retina(camera) if retina is None else retina
    rows = distance_table(camera, retina)
    return {
        "camera": camera.params(),
        "retina": {
            "size": retina.size,
            "exponent": retina.exponent,
            "max_radius_px": retina.max_radius_px,
            "blur_sigma": retina.blur_sigma,
            "gray_black": retina.gray_black,
            "robot_center_rc": list(retina.robot_center),
        },
        "distance_table": [asdict(r) for r in rows],
        "thresholds": threshold_meanings(rows),
        "step_motion": [asdict(r) for r in step_motion(camera, retina)],
    }


def _figure(cal: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.8))
    d = [r["distance_cm"] for r in cal["distance_table"]]
    ax1.plot(d, [r["geometric_px"] for r in cal["distance_table"]], "-", label="geometric")
    ax1.plot(d, [r["retina_px"] for r in cal["distance_table"]], "o", ms=3, label="rendered")
    for t, mean in cal["thresholds"].items():
        ax1.axhline(float(t), color="grey", lw=0.6, ls=":")
        geo, first = mean["geometric_cm"], mean["first_above_cm"]
        text = f"{t} px = {geo:.0f} cm" if geo is not None else f"{t} px"
        if first is not None:
            text += f" (rendered: > {t} px from {first:g} cm)"
        ax1.text(d[-1], float(t), text, va="bottom", ha="right", fontsize=8)
    ax1.set_xlabel("brick distance from the robot's front (cm)")
    ax1.set_ylabel("front-sector distance (retina px)")
    ax1.set_title("Distance calibration (lying NF brick ahead)")
    ax1.legend(loc="upper left")
    rows = cal["step_motion"]
    x = np.arange(len(rows))
    ax2.bar(x - 0.2, [r["median_px"] for r in rows], 0.4, label="median")
    ax2.bar(x + 0.2, [r["max_px"] for r in rows], 0.4, label="max")
    ax2.axhline(5.0, color="red", lw=0.8, ls="--", label="5 px (11 x 11 window radius)")
    ax2.set_xticks(x, [f"{r['vl']:g},{r['vr']:g}" for r in rows], rotation=90, fontsize=6)
    ax2.set_ylabel("image motion per 2 s step (retina px)")
    ax2.set_title("Per-step motion, P1 velocity set (vL,vR mm/s)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def write_calibration(
    out_dir: str | Path, camera: OmniCamera | None = None, retina: Retina | None = None
) -> tuple[Path, Path]:
    """Write ``calibration.json`` and ``calibration.png`` into ``out_dir`` (atomically).

    Returns:
        ``(json_path, png_path)``.
    """
    out_dir = Path(out_dir)
    cal = calibrate(camera, retina)
    json_path = write_text_atomic(out_dir / "calibration.json", json.dumps(cal, indent=1) + "\n")
    png_path = out_dir / "calibration.png"
    _figure(cal, png_path)
    return json_path, png_path


def _main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Write the camera/retina calibration.")
    parser.add_argument("--out", default="docs", help="output directory (default: docs)")
    args = parser.parse_args(argv)
    j, p = write_calibration(args.out)
    print(f"wrote {j} and {p}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main())
