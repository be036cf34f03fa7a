"""P3's sizes per scale and its first stage: the recordings and the two trained CTRNNs.

Stage ``p3-models`` (cached with :meth:`RunContext.artifact`): record the five basic self-motion
sequences and the cup-motion sequences in the head world, train the self-motion predictor
(4 I/O + 10 context units) and the visual feature predictor (2 I/O + 10 context units); saves
both recordings (HDF5) and both model directories.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, ClassVar

from anticipation._seeding import resolve_rng
from anticipation.errors import ConfigError
from anticipation.experiments.base import RunContext, StageTask
from anticipation.experiments.config import ExperimentConfig
from anticipation.explore.head_recording import (
    load_recording,
    record_object_motion,
    record_self_motion,
    save_recording,
)
from anticipation.models.ctrnn import CTRNN
from anticipation.simulate.tracking import P3Models


@dataclasses.dataclass(frozen=True)
class P3Config(ExperimentConfig):
    """The sizes every P3 experiment shares (the models, the Fig. 4 trials, the trial counts).

    Attributes:
        scale: the scale these sizes belong to (named in the notes).
        sm_samples: samples per basic self-motion sequence.
        sm_epochs: training epochs of the self-motion CTRNN.
        obj_sequences: cup-motion sequences recorded (P3 §II-C.2: 46).
        obj_epochs: training epochs of the feature CTRNN.
        jump_trials: Fig. 4 trials.
        jumps_per_trial: jumps per Fig. 4 trial (the issue: >= 20 jumps in all at paper scale).
        hold_steps: cycles the cup rests between jumps.
        occlusion_trials: Fig. 7 crossings.
        switch_trials: Fig. 8 trials.
    """

    scale: str = "quick"
    sm_samples: int = 8
    sm_epochs: int = 3000
    obj_sequences: int = 46
    obj_epochs: int = 800
    jump_trials: int = 4
    jumps_per_trial: int = 6
    hold_steps: int = 28
    occlusion_trials: int = 10
    switch_trials: int = 6

    PER_SCALE: ClassVar[dict[str, dict[str, Any]]] = {
        "tiny": {
            "scale": "tiny",
            "sm_samples": 8,
            "sm_epochs": 1500,
            "obj_sequences": 10,
            "obj_epochs": 120,
            "jump_trials": 1,
            "jumps_per_trial": 3,
            "hold_steps": 24,
            "occlusion_trials": 2,
            "switch_trials": 2,
        },
        "quick": {
            "scale": "quick",
            "sm_samples": 8,
            "sm_epochs": 3000,
            "obj_sequences": 46,
            "obj_epochs": 800,
            "jump_trials": 4,
            "jumps_per_trial": 6,
            "hold_steps": 28,
            "occlusion_trials": 10,
            "switch_trials": 6,
        },
        "paper": {
            "scale": "paper",
            "sm_samples": 8,
            "sm_epochs": 6000,
            "obj_sequences": 46,
            "obj_epochs": 3000,
            "jump_trials": 6,
            "jumps_per_trial": 6,
            "hold_steps": 28,
            "occlusion_trials": 20,
            "switch_trials": 10,
        },
    }


SIZES: dict[str, dict[str, Any]] = {
    s: {k: v for k, v in kw.items() if k != "scale"} for s, kw in P3Config.PER_SCALE.items()
}
"""The sizes of :class:`P3Config` per scale as plain dicts (for ``anticipation train``'s
recipes)."""

SM_STEP_DEG = (1.0, 0.8)
"""Joint change per sample of the basic sequences (yaw, pitch), degrees: a slow motion."""


def sizes(scale: str) -> dict[str, Any]:
    """The sizes of ``scale`` (one of tiny, quick, paper) as a dict."""
    if scale not in SIZES:
        raise ConfigError(f"P3 pipeline: scale {scale!r} unknown; allowed {sorted(SIZES)}")
    return dict(SIZES[scale])


def config_of(ctx: RunContext, cfg: P3Config | None) -> P3Config:
    """``cfg``, or the sizes of ``ctx.scale`` when ``None``."""
    return P3Config.for_scale(ctx.scale) if cfg is None else cfg


def _build_models(tmp: Path, cfg: P3Config, seed: int) -> None:
    rng = resolve_rng(seed)
    sm = record_self_motion(n_samples=cfg.sm_samples, step_deg=SM_STEP_DEG, seed=rng)
    obj = record_object_motion(n_sequences=cfg.obj_sequences, seed=rng)
    save_recording(sm, tmp / "self_motion.h5")
    save_recording(obj, tmp / "object.h5")
    net_sm = CTRNN(n_epochs=cfg.sm_epochs, closed_loop=1.0, seed=rng, progress=False)
    net_sm.fit(sm.sequences).save(tmp / "self_motion")
    net_f = CTRNN(
        n_epochs=cfg.obj_epochs, closed_loop=0.0, learning_rate=0.01, seed=rng, progress=False
    )
    net_f.fit(obj.sequences).save(tmp / "feature")
    (tmp / "training.json").write_text(
        json.dumps(
            {
                "self_motion_final_mse": net_sm.final_loss_,
                "feature_final_mse": net_f.final_loss_,
                "self_motion_names": sm.names,
            }
        ),
        "utf-8",
    )


def models(ctx: RunContext, cfg: P3Config | None = None) -> P3Models:
    """Record and train (cached stage ``p3-models``) the two predictors of ``cfg``."""
    cfg = config_of(ctx, cfg)
    params = {
        "sm_samples": cfg.sm_samples,
        "sm_epochs": cfg.sm_epochs,
        "obj_sequences": cfg.obj_sequences,
        "obj_epochs": cfg.obj_epochs,
        "sm_step_deg": SM_STEP_DEG,
    }
    path = ctx.artifact("p3-models", params, lambda tmp: _build_models(tmp, cfg, ctx.seed))
    return P3Models.load(path)


def stages(ctx: RunContext) -> list[StageTask]:
    """The ``p3-models`` stage of the scale's sizes (``Experiment.stages``), built ahead."""
    return [StageTask(models)]


def training_summary(m: P3Models) -> dict[str, Any]:
    """Final training MSEs and the recordings' sizes."""
    info = json.loads((m.directory / "training.json").read_text("utf-8"))
    sm = load_recording(m.directory / "self_motion.h5", "self-motion")
    obj = load_recording(m.directory / "object.h5", "object")
    info["n_self_motion_sequences"] = len(sm.sequences)
    info["self_motion_lengths"] = [len(s) for s in sm.sequences]
    info["n_object_sequences"] = len(obj.sequences)
    info["object_lengths_range"] = [min(map(len, obj.sequences)), max(map(len, obj.sequences))]
    return info


def scale_note(cfg: P3Config | RunContext) -> str:
    """One sentence on the sizes used at this scale (``cfg``, or a run context's scale)."""
    if isinstance(cfg, RunContext):
        cfg = P3Config.for_scale(cfg.scale)
    return (
        f"Scale {cfg.scale}: self-motion CTRNN {cfg.sm_epochs} epochs on 5 sequences of "
        f"{cfg.sm_samples} samples; feature CTRNN {cfg.obj_epochs} epochs on "
        f"{cfg.obj_sequences} cup sequences of 30-60 samples."
    )
