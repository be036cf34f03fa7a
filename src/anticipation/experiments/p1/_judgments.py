"""Shared pieces of P1's judgment experiments (Figs. 9-17): scenes, training runs, drawings.

The four experiment modules (``p1_fig10``, ``p1_fig13``, ``p1_fig15``, ``p1_fig16``) judge the
shipped test scenes from their *camera images*: each scene is rendered by ``PioneerWorld`` at the
robot's pose and processed by the ``Retina``; the scene files' ground truth (``label``,
``distance_m``) is only used to score the verdicts afterwards.

P1 averages over six training-run combinations: two trainings of the forward model times three
of the mixture model (§4.1). :func:`training_runs` builds them through the models pipeline
(``experiments._p1_pipeline``); :func:`run_plan_task` and :func:`run_search_task` are the
module-level tasks that ``ctx.map`` sends to the executor, one per training run, each loading
its two model directories and running one plan on every scene at once (the scenes share the
anticipator's batches).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext, stable_hash


@dataclass(frozen=True)
class TrainingRun:
    """One training-run combination: a forward model and a denoiser (model directories).

    ``prediction_noise`` is the forward model's measured s², given to the denoiser
    (:func:`~anticipation.experiments.p1._pipeline.prediction_noise`).
    """

    label: str
    forward: str
    denoiser: str | None
    prediction_noise: float = 0.0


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


def training_runs(
    ctx: RunContext, q: int = 5, denoiser_runs: int | None = None
) -> list[TrainingRun]:
    """The training-run combinations of this scale: forward runs x denoiser runs.

    The numbers per scale are ``_p1_pipeline.RUNS`` (P1 §4.1: 2 x 3 = 6 at paper scale).

    Args:
        ctx: the run context.
        q: principal components of the denoiser (P1: 5).
        denoiser_runs: use only the first this many denoiser trainings (a budget cut for
            sweeps that train a denoiser per value); ``None``: all of the scale's.
    """
    from anticipation.experiments.p1 import _pipeline as pipe

    n_fwd, n_den = pipe.RUNS[ctx.scale]
    if denoiser_runs is not None:
        n_den = min(n_den, denoiser_runs)
    runs = []
    for i in range(n_fwd):
        fwd = pipe.p1_forward(ctx, run=i)
        s2 = pipe.prediction_noise(ctx, run=i)
        for j in range(n_den):
            den = pipe.p1_denoiser(ctx, run=j, q=q)
            runs.append(TrainingRun(f"F{i + 1}D{j + 1}", str(fwd), str(den), s2))
    return runs


def runs_caveat(runs: list[TrainingRun]) -> str:
    """The report's caveat for a judgment resting on fewer training runs than P1's 2 × 3.

    Example:
        >>> runs_caveat([TrainingRun("F1D1", "f", "d", 0.0)])
        'rests on one training run (P1: 6 combinations of 2 forward and 3 denoiser runs)'
    """
    forward = {r.forward for r in runs}
    p1 = "P1: 6 combinations of 2 forward and 3 denoiser runs"
    if len(runs) == 1:
        return f"rests on one training run ({p1})"
    if len(forward) == 1:
        return f"{len(runs)} runs sharing one forward-model training ({p1})"
    if len(runs) < 6:
        return f"rests on {len(runs)} training runs ({p1})"
    return ""


def load_run(run: TrainingRun) -> Any:
    """The anticipator (forward model then denoiser) of one training run."""
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.registry import load_forward_model
    from anticipation.simulate.rollout import Anticipator

    forward = load_forward_model(run.forward)
    denoiser = None if run.denoiser is None else PatchDenoiser.load(run.denoiser)
    if denoiser is not None:
        denoiser.prediction_noise = run.prediction_noise
    return Anticipator(forward, denoiser)


def run_plan_task(
    run: TrainingRun, plan: Any, images: np.ndarray, center: tuple[float, float], keep: bool
) -> dict[str, Any]:
    """One training run's simulations of ``plan`` on every scene (an executor task).

    Returns:
        ``{"verdicts", "steps", "sectors", "commands", "images"}`` per scene, plain arrays.
    """
    import time

    from anticipation.simulate.plans import retina_sectors

    anticipator = load_run(run)
    start = time.perf_counter()
    res = plan.run(anticipator, images, retina_sectors(center=center), keep=keep)
    return {
        "verdicts": res.verdicts,
        "steps": res.steps,
        "sectors": res.sectors,
        "commands": res.commands,
        "images": res.images,
        "wall_s": time.perf_counter() - start,
    }


def map_plan(
    ctx: Any, plan: Any, runs: list[TrainingRun], scenes: Any, keep: bool, desc: str
) -> list[dict[str, Any]]:
    """Simulate ``plan`` on every scene of ``scenes`` for each training run, on ``ctx``'s executor.

    Returns:
        One :func:`run_plan_task` result per run, in the order of ``runs``.
    """
    n = len(runs)
    return ctx.map(
        run_plan_task,
        list(runs),
        [plan] * n,
        [scenes.images] * n,
        [scenes.center] * n,
        [keep] * n,
        desc=desc,
    )


def run_search_task(
    run: TrainingRun,
    search: Any,
    images: np.ndarray,
    center: tuple[float, float],
    depths: list[int],
    replay: int | None,
) -> dict[str, Any]:
    """One training run's recursive-search sweep over ``depths`` (an executor task).

    Args:
        run: the training run.
        search: a ``RecursiveSearch`` (its ``max_depth`` is ignored; ``depths`` are swept).
        images: ``(S, 40, 40)`` start images.
        center: the retina's robot centre.
        depths: maximum depths to evaluate (from one exhaustive expansion).
        replay: index of a scene whose path at ``search.max_depth`` is replayed for a figure.
    """
    from anticipation.simulate.plans import retina_sectors

    anticipator = load_run(run)
    sectors = retina_sectors(center=center)
    sweep = search.sweep(anticipator, images, sectors, depths)
    out: dict[str, Any] = {
        "depths": {
            d: {
                "verdicts": r.verdicts,
                "steps": r.steps,
                "computed_steps": r.computed_steps,
                "paths": r.paths,
            }
            for d, r in sweep.items()
        },
        "wall_s": next(iter(sweep.values())).wall_s,
    }
    if replay is not None and search.max_depth in sweep:
        r = sweep[search.max_depth]
        if r.commands[replay] is not None:
            cmds = r.commands[replay]
        else:
            path, last = r.deepest[replay]
            cmds = search.path_commands(path, last)
        seq = search.replay(anticipator, images[replay], cmds)
        out["replay"] = {"images": seq, "sectors": sectors(seq), "commands": cmds}
    return out


def run_depth_first_task(
    run: TrainingRun, search: Any, images: np.ndarray, center: tuple[float, float]
) -> dict[str, Any]:
    """The literal depth-first search and the level-order one on the same scenes (timing)."""
    from dataclasses import replace

    from anticipation.simulate.plans import retina_sectors

    anticipator = load_run(run)
    sectors = retina_sectors(center=center)
    out = {}
    for order in ("depth_first", "level"):
        r = replace(search, order=order).run(anticipator, images, sectors)
        out[order] = {
            "verdicts": r.verdicts,
            "steps": r.steps,
            "computed_steps": r.computed_steps,
            "wall_s": r.wall_s,
        }
    return out


# -------------------------------------------------------------------------------- drawings
SECTOR_BEARINGS_DEG = ((18.0, 54.0), (-18.0, 18.0), (-54.0, -18.0))
"""Bearings (robot's left positive) of the left, front and right sectors (P1 §4.2)."""


def annotate(
    image: np.ndarray,
    center: tuple[float, float],
    sectors: np.ndarray | None = None,
    scale: int = 8,
) -> np.ndarray:
    """An RGB picture of a mental image in P1's style (Figs. 9, 12, 13).

    White background, obstacles black (gray value 1), the robot's centre as a small green
    circle and, when ``sectors`` is given, each frontal sector's distance as a red circle
    segment. The image is shown as the camera sees it (forward up, mirror reversed: the robot's
    left sector is drawn on the image's right).

    Args:
        image: ``(40, 40)`` in [0, 1].
        center: ``(row, col)`` robot centre in retina pixels.
        sectors: ``(3,)`` px distances (left, front, right, robot's view), or ``None``.
        scale: output pixels per retina pixel.

    Returns:
        uint8 ``(40 * scale, 40 * scale, 3)``.
    """
    gray = (255 * (1 - np.clip(np.asarray(image, dtype=np.float64), 0, 1))).astype(np.uint8)
    rgb = np.repeat(np.kron(gray, np.ones((scale, scale), dtype=np.uint8))[..., None], 3, axis=2)
    h, w = rgb.shape[:2]
    cr, cc = (center[0] + 0.5) * scale, (center[1] + 0.5) * scale

    def dot(r: np.ndarray, c: np.ndarray, colour: tuple[int, int, int]) -> None:
        r, c = np.rint(r).astype(int), np.rint(c).astype(int)
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        for dr in (0, 1):
            for dc in (0, 1):
                rr, ccc = np.clip(r[ok] + dr, 0, h - 1), np.clip(c[ok] + dc, 0, w - 1)
                rgb[rr, ccc] = colour

    t = np.linspace(0, 2 * np.pi, 64)
    dot(cr + 1.5 * scale * np.cos(t), cc + 1.5 * scale * np.sin(t), (0, 160, 0))
    if sectors is not None:
        for (lo, hi), d in zip(SECTOR_BEARINGS_DEG, np.asarray(sectors), strict=True):
            b = np.radians(np.linspace(lo, hi, 48))
            dot(cr - d * scale * np.cos(b), cc + d * scale * np.sin(b), (220, 0, 0))
    return rgb


def save_gif(path: Path, frames: list[np.ndarray], seconds_per_frame: float = 0.4) -> None:
    """Write an animated GIF atomically (the report shows mental simulations as GIFs)."""
    from anticipation._atomic import write_bytes_atomic

    write_bytes_atomic(path, gif_bytes(frames, seconds_per_frame))


def gif_bytes(frames: list[np.ndarray], seconds_per_frame: float = 0.4) -> bytes:
    """An animated GIF (looping) of uint8 frames ``(H, W)`` or ``(H, W, 3)``."""
    import imageio.v3 as iio

    return iio.imwrite(
        "<bytes>",
        [np.asarray(f, dtype=np.uint8) for f in frames],
        extension=".gif",
        duration=int(round(1000 * seconds_per_frame)),
        loop=0,
    )


def save_strip(
    path: Path, rows: list[list[np.ndarray]], row_titles: list[str], col_titles=None
) -> None:
    """A grid of annotated images (rows of a figure like P1 Fig. 9 or Fig. 13) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from anticipation._atomic import atomic_path

    n_rows, n_cols = len(rows), max(len(r) for r in rows)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(1.3 * n_cols, 1.45 * n_rows), squeeze=False)
    for i, row in enumerate(rows):
        for j in range(n_cols):
            ax = axes[i, j]
            ax.axis("off")
            if j < len(row):
                ax.imshow(row[j])
                if col_titles is not None:
                    ax.set_title(col_titles[i][j], fontsize=6)
        axes[i, 0].text(
            -0.1, 0.5, row_titles[i], transform=axes[i, 0].transAxes, ha="right", fontsize=7
        )
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def pick_frames(n: int, at_most: int) -> list[int]:
    """Indices of at most ``at_most`` of ``n`` frames, evenly spread, first and last included."""
    if n <= at_most:
        return list(range(n))
    return sorted({int(round(i)) for i in np.linspace(0, n - 1, at_most)})


def min_mean_max(values: np.ndarray, axis: int = 0) -> dict[str, list[float]]:
    """``{"mean", "min", "max"}`` of ``values`` along ``axis`` (over training runs)."""
    v = np.asarray(values, dtype=np.float64)
    return {
        "mean": v.mean(axis=axis).tolist(),
        "min": v.min(axis=axis).tolist(),
        "max": v.max(axis=axis).tolist(),
    }
