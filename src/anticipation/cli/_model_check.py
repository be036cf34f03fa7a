"""A cheap check, before a judgment, that the forward model has learned something.

The model manifests store the training history (training and held-out loss) but no baseline to
compare it with, so ``judge`` measures one: in the judged scene, from the robot's pose, the
world's true next image after a few P1 exploration commands (one 2 s step each), against the
forward model's one-step prediction and against "image unchanged" (the start image kept). A
model whose error is no better than "image unchanged" is clearly under-trained (P1 §3.3's
models reach 0.2–0.3 of it); the judgment then runs with a warning. The ground-truth world is
used here to *rate the model* only, never by the judgment itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

CHECK_COMMANDS = ((50.0, 50.0), (-50.0, -50.0), (25.0, -25.0), (-25.0, 25.0))
"""Wheel speeds (mm/s) of the check: forward, backward and both turns on the spot (P1 §3.1)."""
MIN_CHANGE = 1e-3
"""Below this "image unchanged" MSE the scene barely changes in one step: nothing to rate."""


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
    start, after = [], []
    for vl, vr in CHECK_COMMANDS:
        world.reset()
        start.append(retina.process(world.observe()))
        world.step(vl, vr)
        after.append(retina.process(world.observe()))
    x = np.asarray(start, dtype=np.float32)
    y = np.asarray(after, dtype=np.float32)
    pred = forward.predict(x, np.asarray(CHECK_COMMANDS, dtype=np.float32))
    pred = np.asarray(pred.detach().cpu().numpy() if hasattr(pred, "detach") else pred)
    unchanged = float(np.mean((x - y) ** 2))
    if not np.isfinite(pred).all():
        return {"model": float("inf"), "unchanged": unchanged}
    if unchanged < MIN_CHANGE:
        return None
    return {"model": float(np.mean((pred - y) ** 2)), "unchanged": unchanged}


def under_training_warning(scene: Any, retina: Any, forward: Any, seed: int, where: str) -> str:
    """A warning if the forward model is no better than "image unchanged" here, else ``""``."""
    err = one_step_errors(scene, retina, forward, seed)
    if err is None or err["model"] < err["unchanged"]:
        return ""
    return (
        f"{where}: the forward model predicts this scene's next image no better than 'image "
        f"unchanged' (one-step MSE {err['model']:.3g} vs {err['unchanged']:.3g} over "
        f"{len(CHECK_COMMANDS)} commands); it looks under-trained and the verdict may mean "
        "nothing. Train it longer: anticipation train forward --scale quick (or paper)"
    )
