"""Shared stages of P2's experiments: the sizes per scale, the two datasets, the sector model.

Every stage goes through :meth:`RunContext.artifact`, so the experiments ``p2.fig4`` …
``p2.table1`` of one run share one collection of ``p2-train`` and ``p2-test`` and one trained
network (P2 §3: "all results … were obtained by using the same MLP"). Sizes per scale are the
fields of :class:`P2Config` (``_config``); ``paper`` is the paper's, ``quick`` and ``tiny`` are
smaller and say so in each experiment's notes. The circle scene, P2's camera and the
too-close distances are in ``_circle`` (re-exported here).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext, StageTask
from anticipation.experiments.p2._circle import (
    CIRCLE_GROUP,
    FRONT_SECTOR,
    camera,
    circle_center,
    circle_scene,
    draw_circle,
    too_close_px,
    world,
)
from anticipation.experiments.p2._config import (
    SIZES,
    P2Config,
    config_of,
    scale_note,
    sizes,
)
from anticipation.simulate.chain import Chain


def dataset_path(ctx: RunContext, protocol: str) -> Path:
    """Collect ``protocol`` (``"p2-train"`` or ``"p2-test"``) once per run; return the file."""
    from anticipation.explore.protocols import collect

    def build(tmp: Path) -> None:
        collect(protocol, scale=ctx.scale, seed=ctx.seed, out_path=tmp / "data.h5", progress=False)

    params = {"protocol": protocol, "camera": camera().params(), "v": 2}
    return ctx.artifact(f"{protocol}-data", params, build) / "data.h5"


def stages(ctx: RunContext, need: tuple[str, ...] = ("model",)) -> list[StageTask]:
    """The P2 stages an experiment declares (``Experiment.stages``), built ahead by the driver.

    ``need`` names them: ``"p2-train"``, ``"p2-test"`` (the datasets) and ``"model"`` (the
    sector model of :func:`model_dir`, trained on ``p2-train``).
    """
    train = StageTask(dataset_path, ("p2-train",))
    named = {
        "p2-train": train,
        "p2-test": StageTask(dataset_path, ("p2-test",)),
        "model": StageTask(model_dir, after=(train,)),
    }
    return [named[n] for n in need]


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
        a single one outweighs thousands of ordinary patterns (how many there are, and what
        leaving them out does to Fig. 10: ``docs/results/p2.md``). :func:`model_dir` and
        ``anticipation train`` leave them out.
    """
    blind = (np.abs(np.asarray(ds.frames, dtype=np.float64) - blind_px()) < tol_px).any(axis=1)
    return ~(blind[ds.src] | blind[ds.dst])


def model_dir(ctx: RunContext, cfg: P2Config | None = None) -> Path:
    """Train the sector model on ``p2-train`` once per run; return its model directory.

    The patterns with a blind sector (:func:`seen_patterns`) are left out of the training set.
    ``cfg`` gives the RPROP epochs (default: the sizes of ``ctx.scale``).
    """
    from anticipation.explore.dataset import load_dataset
    from anticipation.models.io import record_training_data, training_data
    from anticipation.models.sector_mlp import SectorForwardModel

    data_path = dataset_path(ctx, "p2-train")
    epochs = config_of(ctx, cfg).epochs

    def build(tmp: Path) -> None:
        data = load_dataset(data_path, kind="sectors")
        source = training_data(data_path, content_hash=data.content_hash)
        data = data.subset(seen_patterns(data))
        SectorForwardModel(epochs=epochs, seed=ctx.seed).fit(data).save(tmp / "model")
        record_training_data(tmp / "model", source)

    params = {"data": str(data_path.parent.name), "epochs": epochs, "drop_blind": True}
    return ctx.artifact("p2-sector-model", params, build) / "model"


def model(ctx: RunContext, cfg: P2Config | None = None) -> Any:
    """The trained :class:`~anticipation.models.sector_mlp.SectorForwardModel` of this run."""
    from anticipation.models.sector_mlp import SectorForwardModel

    return SectorForwardModel.load(model_dir(ctx, cfg))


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


def chain_errors(model: Any, series: list[tuple[np.ndarray, np.ndarray]]) -> list[np.ndarray]:
    """Squared error per sector after each link, one array [L, 10] per series (px²).

    Each series (:func:`series_of`) is simulated from its first image with its own commands.
    """
    chain = Chain(model)
    out = []
    for frames, commands in series:
        pred = chain.rollout(frames[0], commands)[0]
        out.append((pred[1:] - frames[1:]) ** 2)
    return out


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


__all__ = [
    "CIRCLE_GROUP",
    "FRONT_SECTOR",
    "SIZES",
    "P2Config",
    "blind_px",
    "camera",
    "chain_errors",
    "circle_center",
    "circle_scene",
    "config_of",
    "dataset_path",
    "draw_circle",
    "linear_fit",
    "load",
    "model",
    "model_dir",
    "pyplot",
    "scale_note",
    "seen_patterns",
    "series_of",
    "sizes",
    "stages",
    "too_close_px",
    "world",
]
