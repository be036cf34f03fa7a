"""Cheap checks, before a command relies on a model, that the model has learned something.

The model manifests store the training history but no baseline to compare it with, so the
commands measure one, on data the model has not seen, against the prediction "nothing changes":

* P1's forward model (``judge distance|dead-end``, ``drive --task pass``): in the judged scene,
  from the robot's pose, the world's true next image after a few P1 exploration commands (one
  2 s step each) against the model's one-step prediction and against "image unchanged" (the
  start image kept). P1 §3.3's models reach 0.2–0.3 of "unchanged".
* P2's sector model (``judge center``, ``plan goal``, ``drive --task goal``): the same in the
  scene with P2's camera and 10 sectors, against "sectors unchanged". Measured on
  ``circle.yaml`` (2026-12-17): the quick model (3 000 epochs) 0.07 of "unchanged", 100 epochs
  0.18–0.34, 10 epochs 0.5–0.8, 3 epochs 2.0–2.2, 1 epoch 4–5 (three seeds). In a scene unlike
  P2's circle (the P1 arenas) even the quick model is 10–20 times worse than "unchanged": the
  warning then says that the scene may be the reason.
* P3's CTRNNs (``p3 track``): a fresh recording in the head world (another seed than any
  training recording). The self-motion predictor recalls the five basic sequences from their
  stored initial states, against "joints and image unchanged" (each sequence's first sample
  kept); the feature predictor recognises 8 samples of a moving cup and predicts the next 7
  (one second at 7 Hz), against "cup where last seen". Measured (2026-12-17): quick models 0.04
  (self-motion) and 0.09–0.14 (feature) of the baseline; the tiny recipe's feature predictor
  (120 epochs) 1.8–2.0, 20-epoch models 0.95 and 7–10.

A model no better than its baseline is clearly under-trained; the command then runs with a
warning on stderr (and in ``"warnings"`` of its JSON). The simulated world is used here to *rate
the model* only, never by the judgment, plan or drive itself.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

CHECK_COMMANDS = ((50.0, 50.0), (-50.0, -50.0), (25.0, -25.0), (-25.0, 25.0))
"""Wheel speeds (mm/s) of the P1 check: forward, backward and both turns on the spot (P1 §3.1)."""
SECTOR_COMMANDS = ((40.0, 40.0), (-40.0, -40.0), (40.0, -40.0), (-40.0, 40.0))
"""Wheel speeds (mm/s) of the P2 check: P2 §2.2 pairs, forward, backward and both turns."""
MIN_CHANGE = 1e-3
"""Below this "image unchanged" MSE the scene barely changes in one step: nothing to rate."""
MIN_SECTOR_CHANGE = 1e-2
"""Below this "sectors unchanged" MSE (px²) the sectors barely change: nothing to rate."""
FEATURE_WINDOW = 8
"""Samples the P3 feature check recognises (``simulate.tracking.FEATURE_WINDOW``)."""
FEATURE_AHEAD = 7
"""Samples the P3 feature check predicts: one second at 7 Hz."""
FEATURE_SEQUENCES = 4
"""Cup motions of the P3 feature check (horizontal, vertical, horizontal, vertical)."""
SELF_MOTION_SAMPLES = 8
"""Samples per basic sequence of the P3 self-motion check (the recipes' ``sm_samples``)."""
RETRAIN = {
    "forward": "anticipation train forward --scale quick (or paper)",
    "sector": "anticipation train sector --scale quick (or paper)",
    "self_motion": "anticipation train ctrnn --recording self-motion --scale quick (or paper)",
    "feature": "anticipation train ctrnn --recording object --scale quick (or paper)",
}


def warn(warnings: list[str]) -> list[str]:
    """Print each warning to stderr as ``anticipation: warning: ...``; return the list."""
    for w in warnings:
        print(f"anticipation: warning: {w}", file=sys.stderr, flush=True)
    return warnings


def _message(
    where: str, what: str, err: dict[str, float], over: str, used: str, fix: str, also: str = ""
) -> str:
    return (
        f"{where}: {what} ({over}: MSE {err['model']:.3g} vs {err['unchanged']:.3g}); it looks "
        f"under-trained{also} and the {used} may mean nothing. Train it longer: {fix}"
    )


def _predicted(pred: Any) -> np.ndarray:
    return np.asarray(pred.detach().cpu().numpy() if hasattr(pred, "detach") else pred)


def _one_step_scores(
    world: Any, sense: Any, model: Any, commands: Any, dtype: Any, min_change: float
) -> dict[str, float] | None:
    """``{"model", "unchanged"}`` MSE of one step of ``commands`` from the world's start pose.

    ``sense`` turns a camera image into the model's input; ``None`` when the sensed values
    barely change (below ``min_change``), an infinite model error when it predicts non-finite
    values.
    """
    start, after = [], []
    for vl, vr in commands:
        world.reset()
        start.append(sense(world.observe()))
        world.step(vl, vr)
        after.append(sense(world.observe()))
    x = np.asarray(start, dtype=dtype)
    y = np.asarray(after, dtype=dtype)
    pred = _predicted(model.predict(x, np.asarray(commands, dtype=dtype)))
    unchanged = float(np.mean((x - y) ** 2))
    if not np.isfinite(pred).all():
        return {"model": float("inf"), "unchanged": unchanged}
    if unchanged < min_change:
        return None
    return {"model": float(np.mean((pred - y) ** 2)), "unchanged": unchanged}


def one_step_errors(scene: Any, retina: Any, forward: Any, seed: int) -> dict[str, float] | None:
    """``{"model": MSE, "unchanged": MSE}`` of one step in ``scene``, or ``None`` if unrated.

    ``None`` when the inputs are not a real scene, retina and forward model (e.g. stand-ins in
    tests) or when the images barely change (:data:`MIN_CHANGE`).
    """
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import Scene

    if not isinstance(scene, Scene) or not callable(getattr(forward, "predict", None)):
        return None
    if not callable(getattr(retina, "process", None)):
        return None
    world = PioneerWorld(scene, seed=np.random.default_rng((seed, 20)), speed_noise_mm_s=0.0)
    return _one_step_scores(world, retina.process, forward, CHECK_COMMANDS, np.float32, MIN_CHANGE)


def under_training_warning(scene: Any, retina: Any, forward: Any, seed: int, where: str) -> str:
    """A warning if the forward model is no better than "image unchanged" here, else ``""``."""
    err = one_step_errors(scene, retina, forward, seed)
    if err is None or err["model"] < err["unchanged"]:
        return ""
    return _message(
        where,
        "the forward model predicts this scene's next image no better than 'image unchanged'",
        err,
        f"one step, {len(CHECK_COMMANDS)} commands",
        "verdict",
        RETRAIN["forward"],
    )


def sector_errors(scene: Any, model: Any, seed: int) -> dict[str, float] | None:
    """``{"model": MSE, "unchanged": MSE}`` (px²) of one step of P2's sectors in ``scene``.

    ``None`` when the inputs are not a real scene and sector model, or when the sectors barely
    change (:data:`MIN_SECTOR_CHANGE`).
    """
    from anticipation.sensing.sectors import SectorSensor
    from anticipation.world.omnicam import p2_camera
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import Scene

    if not isinstance(scene, Scene) or not callable(getattr(model, "predict", None)):
        return None
    world = PioneerWorld(
        scene, camera=p2_camera(), seed=np.random.default_rng((seed, 20)), speed_noise_mm_s=0.0
    )
    sensor = SectorSensor(world.camera)
    return _one_step_scores(
        world, sensor.process, model, SECTOR_COMMANDS, np.float64, MIN_SECTOR_CHANGE
    )


def sector_warning(scene: Any, model: Any, seed: int, where: str, used: str) -> str:
    """A warning if the sector model is no better than "sectors unchanged" here, else ``""``."""
    err = sector_errors(scene, model, seed)
    if err is None or err["model"] < err["unchanged"]:
        return ""
    return _message(
        where,
        "the sector model predicts this scene's next sectors no better than 'sectors unchanged'",
        err,
        f"one step, {len(SECTOR_COMMANDS)} commands, px²",
        used,
        RETRAIN["sector"],
        " (or this scene is unlike P2's circle, where it learned)",
    )


def ctrnn_errors(models: Any, seed: int) -> dict[str, dict[str, float]]:
    """``{"self_motion": {...}, "feature": {...}}`` of P3's predictors on a fresh recording.

    Each value is ``{"model": MSE, "unchanged": MSE}``; a predictor that is not a fitted CTRNN
    (a stand-in in tests) is left out.
    """
    from anticipation.explore.head_recording import record_object_motion, record_self_motion
    from anticipation.models.ctrnn import CTRNN

    out: dict[str, dict[str, float]] = {}
    sm = getattr(models, "self_motion", None)
    if isinstance(sm, CTRNN) and getattr(sm, "n_io_", None) == 4:
        rec = record_self_motion(
            n_samples=SELF_MOTION_SAMPLES, seed=np.random.default_rng((seed, 21))
        )
        truth = np.asarray(rec.sequences, dtype=np.float64)  # (5, T, 4)
        k = min(sm.n_sequences_, len(truth))
        recalled = sm.generate(np.arange(k), truth.shape[1] - 1)
        out["self_motion"] = {
            "model": float(np.mean((recalled[:, 1:] - truth[:k, 1:]) ** 2)),
            "unchanged": float(np.mean((truth[:k, :1] - truth[:k, 1:]) ** 2)),
        }
    feat = getattr(models, "feature", None)
    if isinstance(feat, CTRNN) and getattr(feat, "n_io_", None) == 2:
        n = FEATURE_WINDOW + FEATURE_AHEAD
        rec = record_object_motion(
            n_sequences=FEATURE_SEQUENCES,
            length_range=(n, n),
            seed=np.random.default_rng((seed, 22)),
        )
        seqs = np.asarray(rec.sequences, dtype=np.float64)
        seen, future = seqs[:, :FEATURE_WINDOW], seqs[:, FEATURE_WINDOW:]
        pred = np.asarray(feat.predict_ahead(seen, FEATURE_AHEAD))
        out["feature"] = {
            "model": float(np.mean((pred - future) ** 2)) if np.isfinite(pred).all() else np.inf,
            "unchanged": float(np.mean((seen[:, -1:] - future) ** 2)),
        }
    return out


def p3_warnings(models: Any, seed: int, where: str) -> list[str]:
    """A warning for each P3 predictor no better than its "unchanged" baseline."""
    texts = {
        "self_motion": (
            "the self-motion predictor recalls the five basic sequences no better than "
            "'joints and image unchanged'",
            f"a fresh recording, {SELF_MOTION_SAMPLES} samples each",
        ),
        "feature": (
            "the feature predictor predicts a moving cup no better than 'cup where last seen'",
            f"{FEATURE_SEQUENCES} fresh cup motions, {FEATURE_AHEAD} samples ahead of "
            f"{FEATURE_WINDOW} seen",
        ),
    }
    warnings = []
    for name, err in ctrnn_errors(models, seed).items():
        if err["unchanged"] > 0.0 and err["model"] >= err["unchanged"]:
            what, over = texts[name]
            warnings.append(_message(f"{where}/{name}", what, err, over, "tracking", RETRAIN[name]))
    return warnings
