"""P1 §3.3: one-step prediction error of the forward model on held-out exploration intervals.

The forward model of training run 0 (``_pipeline.p1_forward``) predicts the end image of every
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
not give a number; what a feasibility study measured is in ``docs/results/p1.md``).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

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
from anticipation.experiments.p1 import _stages as S
from anticipation.experiments.p1._config import P1Config
from anticipation.experiments.p1._ego_motion import FlatWorldEgoMotion

ID = "p1.onestep"
CLASS_NAMES = {1: "forward", -1: "backward", 0: "rotation"}


@dataclasses.dataclass(frozen=True)
class OnestepConfig(P1Config):
    """Protocol of ``p1.onestep`` (the same at every scale; the data's size is the pipeline's).

    Attributes:
        ratio_target: the model must reach less than this fraction of the "unchanged" error in
            every moving class.
        batch: held-out patterns per forward-model call.
        examples: held-out examples shown.
    """

    ratio_target: float = 0.5
    batch: int = 256
    examples: int = 4

    PER_SCALE = {"tiny": {}, "quick": {}, "paper": {}}


def _mse(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return ((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2).mean(axis=(1, 2))


def measure(ctx: RunContext, cfg: OnestepConfig) -> dict[str, Any]:
    """Predict every held-out pattern with the model and both baselines; errors per class.

    Returns:
        ``x``, ``y``, ``pred``, ``ego`` (start, true end, model and ego-motion images),
        ``cmd`` (commands), ``still`` (standing-still mask), ``err`` (squared error per pattern
        per predictor), ``rows`` (per movement class), ``ratios`` (model / unchanged per moving
        class) and ``history`` (the forward model's training history or ``None``).
    """
    from anticipation.explore.protocols import movement_class
    from anticipation.models.registry import load_forward_model

    _, held = pipe.p1_split(ctx)
    model = load_forward_model(pipe.p1_forward(ctx, run=0))
    x = np.asarray(held.frames, np.float32)[held.src]
    y = np.asarray(held.frames, np.float32)[held.dst]
    cmd = np.asarray(held.commands, np.float32)
    b = cfg.batch
    pred = np.concatenate(
        [model.predict(x[i : i + b], cmd[i : i + b]).numpy() for i in range(0, len(x), b)]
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
    return {
        "x": x,
        "y": y,
        "pred": pred,
        "ego": ego,
        "cmd": cmd,
        "still": still,
        "err": err,
        "rows": rows,
        "ratios": ratios,
        "history": getattr(model, "history_", None),
    }


def figures(ctx: RunContext, cfg: OnestepConfig, measured: dict[str, Any]) -> list[Figure]:
    """Errors per class with the training curves, and held-out examples."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, err, hist = measured["rows"], measured["err"], measured["history"]
    x, y, pred, ego, cmd = (measured[k] for k in ("x", "y", "pred", "ego", "cmd"))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    names = [r["class"] for r in rows]
    w = 0.27
    for i, k in enumerate(err):
        axes[0].bar(np.arange(len(rows)) + (i - 1) * w, [r[f"mse_{k}"] for r in rows], w, label=k)
    axes[0].set_xticks(np.arange(len(rows)), names)
    axes[0].set_ylabel("mean squared pixel error")
    axes[0].set_title(f"one-step error on {len(x)} held-out patterns ({cfg.scale})")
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
    moving = np.flatnonzero(~measured["still"])
    pick = moving[np.linspace(0, len(moving) - 1, min(cfg.examples, len(moving))).astype(int)]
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
    return [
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
    ]


def result(cfg: OnestepConfig, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The target of the module docstring and the result."""
    rows, ratios, hist = measured["rows"], measured["ratios"], measured["history"]
    meets = bool(ratios) and all(v < cfg.ratio_target for v in ratios.values())
    return ExperimentResult(
        id=ID,
        title="P1 §3.3: one-step prediction error on held-out intervals vs two baselines",
        values={
            "per_class": rows,
            "overall": {k: float(e.mean()) for k, e in measured["err"].items()},
            "n_held_out": int(len(measured["x"])),
            "training": hist.to_json() if hist is not None else None,
        },
        targets=[
            Target(
                f"model MSE < {cfg.ratio_target} x 'image unchanged' MSE for every moving class",
                {k: round(v, 3) for k, v in ratios.items()},
                meets,
                caveat="forward-model training run 0 only",
            )
        ],
        figures=figures,
        tables={"one-step error per movement class": rows},
        notes="Held-out = 10 % of exploration sequences, excluded from every model's training.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Measure the one-step errors (see the module docstring)."""
    cfg = OnestepConfig.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 §3.3: one-step prediction error vs 'unchanged' and 'ego-motion'",
        run=run,
        stages=functools.partial(S.training_stages, qs=(), forward_runs=1),
    )
)
