"""P1 §3.4: the denoiser's mean number of mixture units ⟨m⟩ and the two steps' complexities.

P1 §3.4: per tile location k the mixture has m_k = N_k/100 + 1 units, N_k the training patches
of that location that are not blank; "the average number of models in the mixture" was
⟨m⟩ = 63.3. One denoising step costs O(n_T ⟨m⟩ q d) with n_T = 100 tiles, q = 5 and d = 64
(8 × 8 patches), one forward step O(n_P n_H n_I) with n_P = 1 600 pixels, n_H = 15 hidden and
n_I = 123 inputs: "for our parameters, these two complexity values were of the same order:
n_T ⟨m⟩ q d ≈ 2·10⁶ and n_P n_H n_I ≈ 3·10⁶"; both steps took about 0.05 s (Athlon 1800+, C++).

Protocol. Each q = 5 denoiser of this scale (``_pipeline.p1_denoiser``, every denoiser
training run) is loaded with :meth:`~anticipation.denoise.patches.PatchDenoiser.load`; its units
per tile are the fitted mixtures' ``n_units`` (0 where a tile location had no non-blank training
patch; P1's rule would give such a tile 1 unit). Reported per run: ⟨m⟩ over the 100 tiles (empty
tiles counted as 0, the cost the denoiser actually pays), over the tiles that have a mixture, and
the mean non-blank training patches per tile N. The forward model of run 0 gives n_P (its active
pixels), n_H and n_I. Timings (median of repeats of one step on one image, this machine) are
reported beside P1's 0.05 s; they are not compared.

Target (P1 states it): the two complexities are of the same order, here
0.1 ≤ n_T ⟨m⟩ q d / (n_P n_H n_I) ≤ 10, with ⟨m⟩ the mean over runs (empty tiles as 0).
"""

from __future__ import annotations

import dataclasses
import functools
import time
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

ID = "p1.units"
PAPER = {
    "mean_units": 63.3,
    "n_T": 100,
    "d": 64,
    "q": 5,
    "n_P": 1600,
    "n_H": 15,
    "n_I": 123,
    "denoise_complexity": 100 * 63.3 * 5 * 64,  # P1 rounds it to 2·10⁶
    "forward_complexity": 1600 * 15 * 123,  # P1 rounds it to 3·10⁶
    "seconds_per_step": 0.05,
}
"""P1 §3.4's values."""
SAME_ORDER = (0.1, 10.0)
"""The ratio range read as "of the same order"."""


@dataclasses.dataclass(frozen=True)
class UnitsConfig(P1Config):
    """Protocol of ``p1.units`` (the same at every scale; the data's size is the pipeline's).

    Attributes:
        q: principal components of the denoisers counted (P1: 5).
        same_order: the complexity ratio range read as "of the same order".
        timing_repeats: timed calls per step (median reported, after one warm-up call).
    """

    q: int = 5
    same_order: tuple[float, float] = SAME_ORDER
    timing_repeats: int = 5

    PER_SCALE = {"tiny": {}, "quick": {}, "paper": {}}


def units_of(den: Any) -> dict[str, Any]:
    """Units per tile of a fitted ``PatchDenoiser`` and their means.

    Returns:
        ``units`` (100 ints, 0 where a tile has no mixture), ``mean_units`` (over all tiles),
        ``mean_units_fitted`` (over tiles with a mixture), ``empty_tiles``, ``mean_patches``
        (non-blank training patches per tile) and ``p1_rule_mean`` (mean of N_k // 100 + 1 over
        all tiles, P1's rule with an empty tile at 1).
    """
    units = np.array([0 if mx is None else int(mx.n_units) for mx in den.mixtures_])
    n = np.asarray(den.n_train_, dtype=np.int64)
    fitted = units[units > 0]
    return {
        "units": units.tolist(),
        "mean_units": float(units.mean()),
        "mean_units_fitted": float(fitted.mean()) if fitted.size else 0.0,
        "empty_tiles": int((units == 0).sum()),
        "mean_patches": float(n.mean()),
        "p1_rule_mean": float((n // den.units_per_patch + 1).mean()),
    }


def _seconds(fn: Any, repeats: int = 5) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls after one warm-up call (s)."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def measure(ctx: RunContext, cfg: UnitsConfig) -> dict[str, Any]:
    """Units of every q denoiser run, the forward model's sizes, one step of each timed.

    Returns:
        ``per_run`` (:func:`units_of` per denoiser run), ``mean_units`` (their mean), ``n_P``,
        ``n_H``, ``n_I`` (forward run 0), the two complexities and their ratio, ``timing``
        (seconds per step) and ``frames`` (training frames per denoiser).
    """
    import torch

    from anticipation.denoise.patches import N_TILES, D, PatchDenoiser
    from anticipation.models.pixel_mlp import PixelForwardModel

    q = cfg.q
    n_den = pipe.RUNS[ctx.scale][1]
    runs = [units_of(PatchDenoiser.load(pipe.p1_denoiser(ctx, run=j, q=q))) for j in range(n_den)]
    mean_m = float(np.mean([r["mean_units"] for r in runs]))
    fwd = PixelForwardModel.load(pipe.p1_forward(ctx, run=0))
    n_p, n_h, n_i = int(np.asarray(fwd.active_).sum()), int(fwd.n_hidden), int(fwd.n_inputs)
    den_cost = N_TILES * mean_m * q * D
    fwd_cost = n_p * n_h * n_i
    frames = pipe.denoiser_frames(ctx, 0)
    image = torch.from_numpy(np.asarray(frames[:1], dtype=np.float32))
    den0 = PatchDenoiser.load(pipe.p1_denoiser(ctx, run=0, q=q))
    command = torch.tensor([[20.0, 20.0]])
    prediction = fwd.predict(image, command)
    timing = {
        "forward_s": _seconds(lambda: fwd.predict(image, command), cfg.timing_repeats),
        "denoise_s": _seconds(lambda: den0.transform(prediction), cfg.timing_repeats),
    }
    return {
        "per_run": runs,
        "mean_units": mean_m,
        "denoise_complexity": den_cost,
        "forward_complexity": fwd_cost,
        "complexity_ratio": den_cost / fwd_cost,
        "n_P": n_p,
        "n_H": n_h,
        "n_I": n_i,
        "timing": timing,
        "frames": int(frames.shape[0]),
        "frame_cap": pipe.DENOISER_SIZES[ctx.scale]["max_images"],
    }


def figures(ctx: RunContext, cfg: UnitsConfig, measured: dict[str, Any]) -> list[Figure]:
    """None: the units and complexities are reported as tables."""
    return []


def result(cfg: UnitsConfig, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The target of the module docstring, the tables and the result."""
    runs, mean_m, timing = measured["per_run"], measured["mean_units"], measured["timing"]
    den_cost, fwd_cost = measured["denoise_complexity"], measured["forward_complexity"]
    n_p, n_h, ratio = measured["n_P"], measured["n_H"], measured["complexity_ratio"]
    table = [
        {
            "denoiser run": j + 1,
            "⟨m⟩ (100 tiles, empty = 0)": r["mean_units"],
            "⟨m⟩ (tiles with a mixture)": r["mean_units_fitted"],
            "empty tiles": r["empty_tiles"],
            "N per tile (mean)": r["mean_patches"],
            "P1's rule N/100 + 1 (mean)": r["p1_rule_mean"],
            "paper ⟨m⟩": PAPER["mean_units"],
        }
        for j, r in enumerate(runs)
    ]
    complexity = [
        {"quantity": "⟨m⟩", "this run": mean_m, "paper": PAPER["mean_units"]},
        {"quantity": "n_T ⟨m⟩ q d", "this run": den_cost, "paper": PAPER["denoise_complexity"]},
        {"quantity": "n_P n_H n_I", "this run": fwd_cost, "paper": PAPER["forward_complexity"]},
        {"quantity": "n_P (pixels predicted)", "this run": n_p, "paper": PAPER["n_P"]},
        {
            "quantity": "n_H · n_I",
            "this run": n_h * measured["n_I"],
            "paper": PAPER["n_H"] * PAPER["n_I"],
        },
        {"quantity": "forward step (s)", "this run": timing["forward_s"], "paper": 0.05},
        {"quantity": "denoising step (s)", "this run": timing["denoise_s"], "paper": 0.05},
    ]
    lo, hi = cfg.same_order
    values = {"q": cfg.q, "per_run": runs, "mean_units": mean_m}
    values["mean_units_fitted"] = float(np.mean([r["mean_units_fitted"] for r in runs]))
    keys = ("denoise_complexity", "forward_complexity", "complexity_ratio", "n_P", "n_H", "n_I")
    values.update({k: measured[k] for k in keys}, timing=timing)
    return ExperimentResult(
        id=ID,
        title="P1 §3.4: mean mixture units ⟨m⟩ and the complexity of the two steps",
        values=values,
        paper=PAPER,
        targets=[
            Target(
                f"n_T ⟨m⟩ q d and n_P n_H n_I of the same order: their ratio in "
                f"[{lo:g}, {hi:g}] (q = {cfg.q}, ⟨m⟩ over the 100 tiles, mean of the runs)",
                {"ratio": ratio, "mean_units": mean_m},
                lo <= ratio <= hi,
                paper={"ratio": PAPER["denoise_complexity"] / PAPER["forward_complexity"]},
            )
        ],
        figures=figures,
        tables={"units per denoiser run": table, "complexity": complexity},
        notes=(
            f"Scale {cfg.scale}: {len(runs)} q = {cfg.q} denoiser run(s); "
            f"training frames per denoiser: {measured['frames']} "
            f"(pipeline cap {measured['frame_cap']}). ⟨m⟩ follows the "
            "amount of training data (m_k = N_k // 100 + 1), so it reaches P1's 63.3 only with "
            "P1's amount of data (paper scale). Timings are one step on one image on this "
            "machine (P1: C++ with BLAS on an Athlon 1800+) and are not a target."
        ),
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = UnitsConfig.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 §3.4: mean mixture units ⟨m⟩ and complexity",
        run=run,
        stages=functools.partial(S.config_stages, UnitsConfig, forward_runs=1),
    )
)
