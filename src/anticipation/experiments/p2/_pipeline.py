"""Shared stages of P2's experiments: the two datasets and the sector forward model.

Every stage goes through :meth:`RunContext.artifact`, so the experiments ``p2.fig9`` …
``p2.fig13`` of one run share one collection of ``p2-train`` and ``p2-test`` and one trained
network (P2 §3: "all results … were obtained by using the same MLP"). Sizes per scale are in
:data:`SIZES`; ``paper`` is the paper's, ``quick`` and ``tiny`` are smaller and say so in each
experiment's notes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext

SIZES: dict[str, dict[str, Any]] = {
    "tiny": {
        "epochs": 100,
        "goal_sequences": 2,
        "goal_runs": 1,
        "goal_max_links": 3,
        "anneal_max_iter": 40,
        "comparison_seeds": 1,
        "rotation_positions": 4,
        "center_headings": 8,
        "fig11_deviations": 20,
    },
    "quick": {
        # P2's 3 000 epochs cost 4 s here; with 1 000 the quick Fig. 10 error reached 2.74 px²
        # at n = 7 (seed 0), with 3 000 it is 2.05 (P2: below 2.4)
        "epochs": 3000,
        "goal_sequences": 2,
        "goal_runs": 6,
        "goal_max_links": 6,
        "anneal_max_iter": 400,
        # 4 x 12 runs per method for the optimiser comparison (about +15 s); one row of it
        # still moves by about +-7 points here
        "comparison_seeds": 4,
        "rotation_positions": 20,
        "center_headings": 8,
        "fig11_deviations": 100,
    },
    "paper": {
        "epochs": 3000,
        "goal_sequences": 2,
        "goal_runs": 50,
        "goal_max_links": 8,
        "anneal_max_iter": 400,
        # the optimiser comparison (CEM vs SA and Powell) pools this many goal seeds of P2's
        # 2 x 50 runs; 100 runs move a row by about +-5 points, 800 by about +-1.7
        "comparison_seeds": 8,
        "rotation_positions": 20,
        "center_headings": 12,
        "fig11_deviations": 100,
    },
}
"""Per-scale sizes: RPROP epochs (P2: 3 000); goal-directed protocol (P2: 2 sequences of 50 runs;
chains up to ``goal_max_links`` links; Carter's ``maxit``); mental rotation (P2: 20 random
positions, plus the exact centre at ``center_headings`` headings); Fig. 11 (P2: 100 deviations per
test pattern). The datasets' sizes are the exploration protocols' own per-scale sizes."""

CIRCLE_GROUP = "p2-circle"
"""Scene group of P2's circle of 15 bricks (P2 Fig. 1)."""
FRONT_SECTOR = 0
"""The sector centred on the robot's heading in SectorSensor's numbering."""


def too_close_px() -> np.ndarray:
    """Per-sector "too close" distances [10] px: the p2 exploration protocols' thresholds.

    The sector straight behind (centre bearing beyond ±162°) uses ``near_astern_px``, the others
    ``near_px`` (:func:`anticipation.explore.protocols.sector_nearest`); the planners'
    proximity penalty punishes predicted poses closer than these (P2 §2.6), so that plans stay
    where the exploration itself was allowed to go. With P2's camera (43 and 44 px) that is
    about 0.2 m from a brick ahead, 0.25 m beside, 0.35 m straight behind, and every sector
    value falls below its threshold before the robot touches a brick (with P1's default camera
    the side sectors read 44.5 px anywhere from 0.1 to 0.3 m beside a brick, so the penalty
    could not tell 0.3 m from contact); P2 §3.2's goals (50-65 px) all lie above them.
    """
    from anticipation.explore.protocols import P2TrainExploration
    from anticipation.sensing.sectors import SectorSensor

    b = (SectorSensor.sector_bearings_deg() + 180.0) % 360.0 - 180.0
    b = np.where(b == -180.0, 180.0, b)
    near = float(P2TrainExploration.near_px)
    astern = float(P2TrainExploration.near_astern_px)
    return np.where(np.abs(b) > 162.0, astern, near)


def sizes(ctx: RunContext) -> dict[str, Any]:
    """The sizes of :data:`SIZES` for ``ctx.scale``."""
    return dict(SIZES[ctx.scale])


def scale_note(ctx: RunContext) -> str:
    """One sentence for an experiment's notes saying which sizes this run used."""
    s = sizes(ctx)
    blind = (
        " The sector model is trained without the p2-train patterns that have a blind sector "
        "(no obstacle seen, the robot pressed against a brick; _p2_pipeline.seen_patterns)."
    )
    if ctx.scale == "paper":
        return (
            "Paper scale: the paper's sizes (3 000 RPROP epochs on about 5 466 patterns)." + blind
        )
    epochs = "" if s["epochs"] == 3000 else f"{s['epochs']} RPROP epochs instead of 3 000, "
    return (
        f"Scale {ctx.scale!r}: smaller than the paper (the protocols' {ctx.scale} dataset sizes, "
        f"{epochs}{s['goal_sequences']}×{s['goal_runs']} goal runs per method instead of "
        "2×50); numbers are indicative only." + blind
    )


def dataset_path(ctx: RunContext, protocol: str) -> Path:
    """Collect ``protocol`` (``"p2-train"`` or ``"p2-test"``) once per run; return the file."""
    from anticipation.explore.protocols import collect

    def build(tmp: Path) -> None:
        collect(protocol, scale=ctx.scale, seed=ctx.seed, out_path=tmp / "data.h5", progress=False)

    params = {"protocol": protocol, "camera": camera().params(), "v": 2}
    return ctx.artifact(f"{protocol}-data", params, build) / "data.h5"


def camera() -> Any:
    """P2's camera (:func:`~anticipation.sensing.sectors.p2_camera`), as the protocols use it."""
    from anticipation.sensing.sectors import p2_camera

    return p2_camera()


def world(scene: Any, seed: int) -> Any:
    """A :class:`~anticipation.world.pioneer.PioneerWorld` of ``scene`` with P2's camera."""
    from anticipation.world.pioneer import PioneerWorld

    return PioneerWorld(scene, camera=camera(), seed=seed)


def load(ctx: RunContext, protocol: str) -> Any:
    """The :class:`~anticipation.explore.dataset.Dataset` of ``protocol`` for this run."""
    from anticipation.explore.dataset import load_dataset

    return load_dataset(dataset_path(ctx, protocol), kind="sectors")


def blind_px() -> np.ndarray:
    """Per-sector "no obstacle seen" values [10] px of P2's sector sensor.

    A sector in which no pixel is red reports its farthest visible pixel (115-170 px with P2's
    camera, against 25-85 px for any brick of the circle). This happens only when the
    robot stands pressed against a brick and a front sector looks out through the gap beside
    it; it is not a distance to the circle, and P2's data, collected "without getting into
    physical contact with any obstacle" (P2 §2.2), never contain it.
    """
    from anticipation.sensing.sectors import p2_sensor

    sensor = p2_sensor()
    return np.asarray(
        sensor.process(np.zeros((*sensor.image_size, 3), dtype=np.uint8)), dtype=np.float64
    )


def seen_patterns(ds: Any, tol_px: float = 1e-3) -> np.ndarray:
    """Mask [P] of the patterns whose two frames see an obstacle in every sector.

    Args:
        ds: a sector :class:`~anticipation.explore.dataset.Dataset`.
        tol_px: a frame's sector counts as blind within this distance of :func:`blind_px`.

    Returns:
        bool [P]; ``False`` for the patterns that start or end at a frame with a blind sector.
        Such a pattern jumps by up to 80 px in one sector, and in P2's squared-error training
        a single one outweighs thousands of ordinary patterns. p2-train, paper scale, seed 0:
        60 of 5 466 patterns; trained with them, the model's error on p2-test was 1.27 px² per
        sector after one link and 5.55 px² after seven (Fig. 10), without them 1.06 and
        1.97 px². :func:`model_dir` and ``anticipation train`` leave them out.
    """
    blind = (np.abs(np.asarray(ds.frames, dtype=np.float64) - blind_px()) < tol_px).any(axis=1)
    return ~(blind[ds.src] | blind[ds.dst])


def model_dir(ctx: RunContext) -> Path:
    """Train the sector model on ``p2-train`` once per run; return its model directory.

    The patterns with a blind sector (:func:`seen_patterns`) are left out of the training set.
    """
    from anticipation.explore.dataset import load_dataset
    from anticipation.models.io import record_training_data, training_data
    from anticipation.models.sector_mlp import SectorForwardModel

    data_path = dataset_path(ctx, "p2-train")
    epochs = sizes(ctx)["epochs"]

    def build(tmp: Path) -> None:
        data = load_dataset(data_path, kind="sectors")
        source = training_data(data_path, content_hash=data.content_hash)
        data = data.subset(seen_patterns(data))
        SectorForwardModel(epochs=epochs, seed=ctx.seed).fit(data).save(tmp / "model")
        record_training_data(tmp / "model", source)

    params = {"data": str(data_path.parent.name), "epochs": epochs, "drop_blind": True}
    return ctx.artifact("p2-sector-model", params, build) / "model"


def model(ctx: RunContext) -> Any:
    """The trained :class:`~anticipation.models.sector_mlp.SectorForwardModel` of this run."""
    from anticipation.models.sector_mlp import SectorForwardModel

    return SectorForwardModel.load(model_dir(ctx))


def series_of(ds: Any) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split a ``p2-test`` dataset into its series.

    Returns:
        One ``(frames [L + 1, 10] px, commands [L, 2] mm/s)`` per series, ordered by step, where
        ``frames[0]`` is the series' first kept image and ``frames[t]`` the image after ``t``
        intervals.
    """
    out = []
    for seq in np.unique(ds.sequence):
        idx = np.flatnonzero(ds.sequence == seq)
        idx = idx[np.argsort(ds.step[idx], kind="stable")]
        idx = idx[ds.src[idx] != ds.dst[idx]]  # no zero-velocity patterns in a test series
        if idx.size == 0:
            continue
        frames = np.concatenate([ds.frames[ds.src[idx[:1]]], ds.frames[ds.dst[idx]]])
        # keep only the contiguous chain (each pattern starts where the previous ended)
        ok = np.concatenate([[True], ds.src[idx[1:]] == ds.dst[idx[:-1]]])
        length = int(np.argmin(ok)) if not ok.all() else idx.size
        out.append(
            (
                frames[: length + 1].astype(np.float64),
                ds.commands[idx[:length]].astype(np.float64),
            )
        )
    return out


def circle_scene() -> Any:
    """The shipped P2 circle scene (P2 Fig. 1)."""
    from anticipation.world.scene import load_scene, shipped_scene_paths

    return load_scene(shipped_scene_paths(CIRCLE_GROUP)[0])


def circle_center(scene: Any) -> tuple[float, float]:
    """Centre of the brick circle (mean of the brick centres), m."""
    xy = np.array([(b.x, b.y) for b in scene.bricks], dtype=np.float64)
    return float(xy[:, 0].mean()), float(xy[:, 1].mean())


def linear_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares line ``y = slope x + intercept``; returns ``(slope, intercept, R²)``."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (slope * x + intercept)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - float((resid**2).sum()) / ss_tot if ss_tot > 0 else 1.0
    return float(slope), float(intercept), r2


def pyplot() -> Any:
    """Matplotlib's pyplot with the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_circle(ax: Any, scene: Any) -> None:
    """Draw the scene's bricks (top view, m) on ``ax``."""
    from matplotlib.patches import Polygon

    from anticipation.world.scene import brick_polygons

    for poly in brick_polygons(scene.bricks):
        ax.add_patch(Polygon(poly, closed=True, color="firebrick", alpha=0.8))
