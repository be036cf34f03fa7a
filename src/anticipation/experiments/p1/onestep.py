"""P1 §3.3: one-step prediction error of the forward model on held-out exploration intervals.

The forward model of training run 0 (``_p1_pipeline.p1_forward``) predicts the end image of every
held-out pattern (10 % of the exploration sequences, never trained on). Its mean squared pixel
error is compared, per movement class (forward, backward, rotation, standing still), with two
baselines measured on the same patterns:

* **unchanged**: the image does not change (prediction = start image);
* **ego-motion**: the start image shifted by the ideal ego-motion of a flat world — every retina
  pixel is taken to show the floor; its floor point is moved by the exact arc of the commanded
  wheel speeds (2 s) and looked up (bilinearly) in the start image. The mapping between floor
  points and retina pixels comes from the default ``OmniCamera`` and ``Retina``, the same ones the
  exploration used. Bricks stand up from the floor, so this baseline smears their upper parts;
  it is what "knowing the geometry" buys without learning.

Target: the model's error is below half the "unchanged" error for every moving class (P1 does
not give a number; a feasibility study here measured 0.2–0.3 ×).
"""

from __future__ import annotations

import math

import numpy as np

from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.p1 import _pipeline as pipe

ID = "p1.onestep"
RATIO_TARGET = 0.5
"""The model must reach at most this fraction of the "unchanged" error in every moving class."""
CLASS_NAMES = {1: "forward", -1: "backward", 0: "rotation"}


class FlatWorldEgoMotion:
    """The "ideal ego-motion of a flat world" baseline predictor for retina images.

    Args:
        camera: the omnidirectional camera (default ``OmniCamera()``).
        retina: the retina processing (default ``Retina(camera)``).
        max_range_m: floor points up to this distance are sampled to build the mapping.
    """

    def __init__(self, camera=None, retina=None, max_range_m: float = 6.0) -> None:
        from scipy.spatial import cKDTree

        from anticipation.sensing.retina import Retina
        from anticipation.world.omnicam import OmniCamera
        from anticipation.world.scene import Pose

        self.camera = camera if camera is not None else OmniCamera()
        self.retina = retina if retina is not None else Retina(self.camera)
        self._origin = Pose(0.0, 0.0, 0.0)
        radii = np.geomspace(0.02, max_range_m, 500)
        angles = np.linspace(-math.pi, math.pi, 1440, endpoint=False)
        rr, aa = np.meshgrid(radii, angles, indexing="ij")
        floor = np.stack([rr.ravel() * np.cos(aa.ravel()), rr.ravel() * np.sin(aa.ravel())], 1)
        rc = self._to_retina(floor)
        ok = np.isfinite(rc).all(axis=1)
        tree = cKDTree(rc[ok])
        grid = np.stack(np.meshgrid(np.arange(40), np.arange(40), indexing="ij"), -1).reshape(-1, 2)
        dist, idx = tree.query(grid.astype(np.float64))
        self._valid = dist < 0.75  # pixel centres with a floor point (inside the mirror's disk)
        self._floor = floor[ok][idx]  # (1600, 2) floor point of each retina pixel, robot frame
        self._cache: dict[tuple[float, float], np.ndarray] = {}

    def _to_retina(self, floor_xy: np.ndarray) -> np.ndarray:
        pts = np.concatenate([floor_xy, np.zeros((floor_xy.shape[0], 1))], axis=1)
        uv = self.camera.project(pts, self._origin)
        return self.retina.to_retina(uv)

    def _source_coords(self, vl: float, vr: float) -> np.ndarray:
        key = (float(vl), float(vr))
        if key not in self._cache:
            from anticipation.world.robot import arc

            p = arc(self._origin, vl, vr, 2.0)
            c, s = math.cos(p.heading), math.sin(p.heading)
            new = self._floor
            old = np.stack(
                [p.x + c * new[:, 0] - s * new[:, 1], p.y + s * new[:, 0] + c * new[:, 1]], 1
            )
            self._cache[key] = self._to_retina(old)
        return self._cache[key]

    def predict(self, images: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """Shift images (B, 40, 40) by the ego-motion of commands (B, 2) mm/s -> (B, 40, 40)."""
        from scipy.ndimage import map_coordinates

        out = np.array(images, dtype=np.float32, copy=True)
        for b, (img, (vl, vr)) in enumerate(zip(images, commands, strict=True)):
            if vl == 0 and vr == 0:
                continue  # no movement: the image is unchanged (exactly, not resampled)
            src = self._source_coords(vl, vr)
            ok = self._valid & np.isfinite(src).all(axis=1)
            vals = map_coordinates(
                img.astype(np.float64), src[ok].T, order=1, mode="constant", cval=0.0
            )
            flat = out[b].reshape(-1)
            flat[ok] = vals
        return out


def _mse(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return ((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2).mean(axis=(1, 2))


def run(ctx: RunContext) -> ExperimentResult:
    """Measure the one-step errors (see the module docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from anticipation.explore.protocols import movement_class
    from anticipation.models.registry import load_forward_model

    _, held = pipe.p1_split(ctx)
    model = load_forward_model(pipe.p1_forward(ctx, run=0))
    x = np.asarray(held.frames, np.float32)[held.src]
    y = np.asarray(held.frames, np.float32)[held.dst]
    cmd = np.asarray(held.commands, np.float32)
    pred = np.concatenate(
        [model.predict(x[i : i + 256], cmd[i : i + 256]).numpy() for i in range(0, len(x), 256)]
    )
    ego = FlatWorldEgoMotion().predict(x, cmd)
    err = {"model": _mse(pred, y), "unchanged": _mse(x, y), "ego_motion": _mse(ego, y)}
    cls = movement_class(cmd)
    still = (cmd == 0).all(axis=1)
    groups = {"standing still": still}
    for c, name in CLASS_NAMES.items():
        groups[name] = (cls == c) & ~still
    rows, ratios = [], {}
    for name, mask in groups.items():
        if not mask.any():
            continue
        row = {"class": name, "patterns": int(mask.sum())}
        for k, e in err.items():
            row[f"mse_{k}"] = float(e[mask].mean())
        # (standing still: both baselines are exact, so no ratio)
        for base in ("unchanged", "ego_motion"):
            denom = row[f"mse_{base}"]
            row[f"model / {base}"] = row["mse_model"] / denom if denom > 0 else None
        rows.append(row)
        if name != "standing still":
            ratios[name] = row["model / unchanged"]
    hist = getattr(model, "history_", None)
    # --- figure: errors per class, and the training curves
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    names = [r["class"] for r in rows]
    w = 0.27
    for i, k in enumerate(err):
        axes[0].bar(np.arange(len(rows)) + (i - 1) * w, [r[f"mse_{k}"] for r in rows], w, label=k)
    axes[0].set_xticks(np.arange(len(rows)), names)
    axes[0].set_ylabel("mean squared pixel error")
    axes[0].set_title(f"one-step error on {len(x)} held-out patterns ({ctx.scale})")
    axes[0].legend()
    if hist is not None:
        axes[1].semilogy(np.arange(1, len(hist.train_loss) + 1), hist.train_loss, label="train")
        if hist.held_out_loss:
            axes[1].semilogy(hist.held_out_epochs, hist.held_out_loss, "o-", label="held out")
        axes[1].axvline(hist.best_epoch, color="gray", ls=":", label="kept")
        axes[1].set_xlabel("RPROP epoch")
        axes[1].set_ylabel("MSE per pixel")
        axes[1].legend()
        axes[1].set_title("forward-model training (run 0)")
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p1_onestep.png", dpi=110)
    # --- figure: examples
    moving = np.flatnonzero(~still)
    pick = moving[np.linspace(0, len(moving) - 1, min(4, len(moving))).astype(int)]
    fig, axes = plt.subplots(len(pick), 4, figsize=(7, 1.9 * len(pick) + 0.3), squeeze=False)
    for r, i in enumerate(pick):
        for c, (img, title) in enumerate(
            [(x[i], "start"), (y[i], "true next"), (pred[i], "model"), (ego[i], "ego-motion")]
        ):
            axes[r, c].imshow(img, cmap="gray_r", vmin=0, vmax=1)
            axes[r, c].set_xticks([])
            axes[r, c].set_yticks([])
            if r == 0:
                axes[r, c].set_title(title, fontsize=9)
        axes[r, 0].set_ylabel(f"({cmd[i, 0]:.0f}, {cmd[i, 1]:.0f})", fontsize=8)
    fig.tight_layout()
    ex_rel = ctx.save_figure(fig, "p1_onestep_examples.png", dpi=110)
    meets = bool(ratios) and all(v < RATIO_TARGET for v in ratios.values())
    return ExperimentResult(
        id=ID,
        title="P1 §3.3: one-step prediction error on held-out intervals vs two baselines",
        values={
            "per_class": rows,
            "overall": {k: float(e.mean()) for k, e in err.items()},
            "n_held_out": int(len(x)),
            "training": hist.to_json() if hist is not None else None,
        },
        targets=[
            Target(
                f"model MSE < {RATIO_TARGET} x 'image unchanged' MSE for every moving class",
                {k: round(v, 3) for k, v in ratios.items()},
                meets,
                caveat="forward-model training run 0 only",
            )
        ],
        figures=[
            Figure(
                rel,
                "One-step mean squared error per movement class on held-out sequences "
                "(model, image unchanged, flat-world ego-motion shift), and the training and "
                "held-out loss of the forward model. P1 gives no number; it shows examples.",
            ),
            Figure(
                ex_rel,
                "Held-out examples: start image, true next image, the model's "
                "prediction, the ego-motion baseline.",
            ),
        ],
        tables={"one-step error per movement class": rows},
        notes="Held-out = 10 % of exploration sequences, excluded from every model's training.",
    )


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 §3.3: one-step prediction error vs 'unchanged' and 'ego-motion'",
        run=run,
    )
)
