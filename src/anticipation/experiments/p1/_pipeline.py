"""P1's shared pipeline stages: exploration data, forward models, denoisers (P1 §3).

Every P1 experiment gets its data and models from these functions (keep their signatures); each
stage is built once through ``ctx.artifact`` (cached by its parameters and seed), returns a path:

* :func:`p1_dataset` ``(ctx) -> Path`` of the P1 exploration dataset (HDF5, ``explore.collect``);
  :func:`p1_split` ``(ctx) -> (train, held_out)``: 10 % of its *sequences* kept out of training.
* :func:`p1_forward` ``(ctx, run) -> Path`` of a forward-model directory (training run ``run``
  = 0, 1, ..., each with its own seed); :func:`prediction_noise` its measured s².
* :func:`p1_denoiser` ``(ctx, run, q=5) -> Path`` of a ``PatchDenoiser`` directory (the Neural
  Gas initialisation of a run is shared by every q), given s² when loaded.

:data:`RUNS` gives the training-run combinations per scale (P1 §4.1: 2 forward × 3 mixture
trainings = 6 at paper scale); the sizes per scale are :data:`FORWARD_RECIPES` (per forward
model) and :data:`DENOISER_SIZES`. ``paper`` is P1's and the thesis' recipe (9 443 patterns,
2 000 epochs of RPROP without early stopping, every frame for the denoiser, Neural Gas t_max =
3 000·m); ``quick`` a budget (4 000 patterns, 200 epochs with early stopping on 10 % held-out
sequences, 1 500 denoiser frames, t_max = 300·m), budgets compared on ``p1.validation``'s
scenes (what they decided: ``docs/results/p1.md``); ``tiny`` seconds-long smoke sizes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from anticipation.experiments.base import RunContext

RUNS: dict[str, tuple[int, int]] = {"tiny": (1, 1), "quick": (1, 2), "paper": (2, 3)}
"""(forward-model trainings, denoiser trainings) per scale."""

HELD_OUT_FRACTION = 0.1
"""Fraction of exploration sequences kept out of all training (the one-step evaluation set)."""

FORWARD_SIZES: dict[str, dict[str, Any]] = {
    "tiny": {"epochs": 15, "held_out": 0.0, "patience": None},
    "quick": {"epochs": 200, "held_out": 0.1, "patience": 60, "eval_every": 10},
    "paper": {"epochs": 2000, "held_out": 0.0, "patience": None},
}
"""PixelForwardModel keyword arguments per scale (the rest are P1's defaults)."""

TRANSPORT_SIZES: dict[str, dict[str, Any]] = {
    scale: {"epochs": epochs, "sharpness": 2.0}
    for scale, epochs in (("tiny", 5), ("quick", 100), ("paper", 200))
}
"""TransportForwardModel keyword arguments per scale (the rest are its defaults); the inference
``sharpness`` 2 was chosen on the validation scenes (``docs/results/p1.md``, 2026-12-18)."""

MODEL_VERSIONS = {"transport": 5}
"""Bumped when a forward model's algorithm changes, so that cached models are not reused."""

FORWARD_RECIPES: dict[str, dict[str, dict[str, Any]]] = {
    "p1": FORWARD_SIZES,
    "transport": TRANSPORT_SIZES,
}
"""Forward model short name (``models.registry.FORWARD_MODEL_NAMES``) -> sizes per scale."""

DENOISER_SIZES: dict[str, dict[str, Any]] = {
    "tiny": {"max_images": 200, "t_max_per_unit": 50.0, "n_iter": 10},
    "quick": {"max_images": 1500, "t_max_per_unit": 300.0, "n_iter": 30},
    "paper": {"max_images": None, "t_max_per_unit": 3000.0, "n_iter": 30},
}
"""Denoiser sizes per scale: training frames (subsampled), Neural Gas steps per unit, EM steps."""

STAGE_VERSION = 1


def p1_dataset(ctx: RunContext) -> Path:
    """The P1 exploration dataset of this scale and seed (built by ``explore.collect``)."""

    def build(tmp: Path) -> None:
        from anticipation.explore.protocols import collect

        collect(
            "p1",
            ctx.scale,
            seed=ctx.seed_for("p1.dataset"),
            out_path=tmp / "p1.h5",
            progress=getattr(ctx, "progress", None) is not False,
        )

    art = ctx.artifact("p1-dataset", {"scale": ctx.scale, "v": STAGE_VERSION}, build)
    return art / "p1.h5"


def p1_split(ctx: RunContext) -> tuple[Any, Any]:
    """``(train, held_out)``: the dataset split by whole sequences (held-out fraction 0.1)."""
    from anticipation.explore.dataset import load_dataset

    data = load_dataset(p1_dataset(ctx), kind="retina")
    return data.split_by_sequence(HELD_OUT_FRACTION, rng=ctx.seed_for("p1.split"))


def denoiser_frames(ctx: RunContext, run: int) -> np.ndarray:
    """The training frames (M, 40, 40) of denoiser run ``run``.

    The frames of the training split, subsampled to ``DENOISER_SIZES[scale]["max_images"]`` with
    the run's seed.
    """
    train, _ = p1_split(ctx)
    used = np.unique(np.concatenate([train.src, train.dst]))
    frames = np.asarray(train.frames, dtype=np.float32)[used]
    cap = DENOISER_SIZES[ctx.scale]["max_images"]
    if cap is not None and frames.shape[0] > cap:
        rng = np.random.default_rng(ctx.seed_for("p1.denoiser.frames", run))
        frames = frames[np.sort(rng.choice(frames.shape[0], cap, replace=False))]
    return frames


def _record_source(model_dir: Path, data_path: Path) -> None:
    """Name the dataset file a model was trained from in its manifest (field ``data``)."""
    from anticipation.explore.dataset import stored_content_hash
    from anticipation.models.io import record_training_data, training_data

    digest = stored_content_hash(data_path)
    record_training_data(model_dir, training_data(data_path, content_hash=digest))


def forward_name(ctx: RunContext) -> str:
    """The forward model the run's P1 experiments use: ``ctx.forward_model`` (default ``p1``)."""
    return getattr(ctx, "forward_model", None) or "p1"


def p1_forward(ctx: RunContext, run: int = 0, model: str | None = None) -> Path:
    """Model directory of forward-model training run ``run``.

    Args:
        ctx: the run context.
        run: training-run index (its own seed).
        model: ``"p1"`` (P1's Eq. 1, a ``PixelForwardModel``) or ``"transport"`` (a
            ``TransportForwardModel``); ``None``: :func:`forward_name` of ``ctx``. Both learn
            from the same dataset and training split.
    """
    name = model or forward_name(ctx)
    if name not in FORWARD_RECIPES:
        raise ValueError(f"unknown forward model {name!r}; allowed: {', '.join(FORWARD_RECIPES)}")
    sizes = FORWARD_RECIPES[name][ctx.scale]
    data_path = p1_dataset(ctx)

    # Paths enter keys relative to the cache (RunContext.artifact_key): the same keys whether
    # --out was given relative, absolute or through a symbolic link.
    params = {"data": data_path, "run": run, "sizes": sizes, "v": STAGE_VERSION}
    stage = "p1-forward" if name == "p1" else f"p1-forward-{name}"
    if name != "p1":
        params["model"] = name
        params["model_version"] = MODEL_VERSIONS[name]
    # Checkpoints live beside the cache under the stage's key: an interrupted training resumes.
    ckpt = ctx.cache_dir / f".{stage}-{ctx.artifact_key(stage, params)}.checkpoint"

    def build(tmp: Path) -> None:
        import shutil

        from anticipation.models.registry import forward_model_class

        train, _ = p1_split(ctx)
        cls = forward_model_class(name)
        # the Eq. 1 model keeps its historical seed key, so its cached runs stay valid
        key = ("p1.forward", run) if name == "p1" else ("p1.forward", name, run)
        model = cls(seed=ctx.seed_for(*key), progress=getattr(ctx, "progress", None), **sizes)
        model.fit(train, checkpoint_dir=ckpt, checkpoint_every=25)
        model.save(tmp / "model")
        _record_source(tmp / "model", data_path)
        shutil.rmtree(ckpt, ignore_errors=True)

    return ctx.artifact(stage, params, build) / "model"


def _neural_gas(ctx: RunContext, run: int) -> Path:
    sizes = DENOISER_SIZES[ctx.scale]
    data_path = p1_dataset(ctx)

    def build(tmp: Path) -> None:
        from anticipation.denoise.patches import PatchDenoiser

        den = PatchDenoiser(
            t_max_per_unit=sizes["t_max_per_unit"],
            seed=ctx.seed_for("p1.denoiser", run),
            progress=getattr(ctx, "progress", None),
        )
        centres = den.neural_gas_init(denoiser_frames(ctx, run))
        np.savez(tmp / "centres.npz", **{f"tile{k}": c for k, c in enumerate(centres)})

    art = ctx.artifact(
        "p1-neural-gas",
        {"data": data_path, "run": run, "sizes": sizes, "v": STAGE_VERSION},
        build,
    )
    return art / "centres.npz"


def prediction_noise(ctx: RunContext, run: int = 0) -> float:
    """s² of forward-model run ``run`` for the denoiser (``PatchDenoiser.prediction_noise``).

    Its one-step prediction error per pixel in the non-blank patches of the held-out
    exploration intervals (:func:`~anticipation.denoise.patches.forward_prediction_noise`): data
    the robot recorded itself and no model was trained on. The same s² serves every q and
    every denoiser run: it describes the forward model's output, not the mixture.
    """
    from anticipation.denoise.patches import forward_prediction_noise
    from anticipation.models.registry import load_forward_model

    model_dir = p1_forward(ctx, run)  # its cache key covers the model, data, run and sizes
    key = (str(model_dir.resolve()), ctx.seed_for("p1.split"))
    if key not in _PREDICTION_NOISE:
        _, held = p1_split(ctx)
        fwd = load_forward_model(model_dir)
        _PREDICTION_NOISE[key] = forward_prediction_noise(fwd, held)
    return _PREDICTION_NOISE[key]


_PREDICTION_NOISE: dict[tuple[str, int], float] = {}
"""Measured s² per (forward model directory, held-out split seed), within one process."""


def p1_denoiser(ctx: RunContext, run: int = 0, q: int = 5) -> Path:
    """Directory of denoiser run ``run``, q components (``gate`` 1: with novelty thresholds).

    Args:
        ctx: the run context.
        run: training-run index (its own seed and its own subsample of frames).
        q: principal components per unit, 0..64 (P1: 5).
    """
    sizes = DENOISER_SIZES[ctx.scale]
    ng_path = _neural_gas(ctx, run)

    def build(tmp: Path) -> None:
        from anticipation.denoise.patches import N_TILES, PatchDenoiser

        data = np.load(ng_path)
        centres = [data[f"tile{k}"] for k in range(N_TILES)]
        den = PatchDenoiser(
            n_components=q,
            t_max_per_unit=sizes["t_max_per_unit"],
            n_iter=sizes["n_iter"],
            seed=ctx.seed_for("p1.denoiser", run),
            progress=getattr(ctx, "progress", None),
        )
        # the EM's own stream: the Neural Gas above consumed the run's seed already
        den.fit(denoiser_frames(ctx, run), means_init=centres)
        den.save(tmp / "model")
        _record_source(tmp / "model", p1_dataset(ctx))

    art = ctx.artifact(
        "p1-denoiser",
        {"ng": ng_path, "run": run, "q": int(q), "sizes": sizes, "v": STAGE_VERSION, "gate": 1},
        build,
    )
    return art / "model"
