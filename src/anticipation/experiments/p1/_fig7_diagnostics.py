"""P1 Fig. 7's diagnostics: where the obstacles of a denoised mental turn are lost, and why.

The target of ``p1.fig7`` counts the true obstacles that vanish or merge over the chained
rollout. These diagnostics separate the causes (no targets; obstacle scores from
:mod:`anticipation.sensing.obstacles`):

* ``one_step_vanished_rate``: one forward step from every *true* image (no chaining, no
  denoiser): what the forward model alone loses per step, a floor for the chained rollouts;
* ``per_step_vanished_rate``: that step followed by the q = 5 denoiser, and the denoiser alone
  on the true images;
* ``vanished_by_blob_size``: vanish rates by the true blob's area (far bricks are small);
* ``vanished_kinds``: *faded* (nothing dark near the true centroid) or *merged or moved*;
* ``q5_faded_where``: of the q = 5 rollout's faded obstacles, lost in the forward step or
  erased by the denoiser;
* ``rotation_deg``: how fast the world, one forward step and the rollouts turn
  (:func:`~anticipation.experiments.p1._ring_rotation.turn_rates`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.sensing.obstacles import (
    THRESHOLD,
    faded_where,
    obstacle_curve,
    vanished_by_size,
    vanished_kinds,
    vanished_rate,
)

DIAGNOSTICS = (
    "one_step_vanished_rate",
    "per_step_vanished_rate",
    "vanished_by_blob_size",
    "vanished_kinds",
    "q5_faded_where",
    "rotation_deg",
)
"""The keys :func:`diagnose` returns, in the report's order."""
Q5 = "q=5"
P1_LITERAL = "q=5, s²=0"
"""The q = 5 rollout with P1's unit choice taken literally (``prediction_noise`` = 0)."""


def diagnose(
    fwd: Any,
    den5: Any,
    s2: float,
    truth: np.ndarray,
    sims: dict[str, np.ndarray],
    cmds: np.ndarray,
) -> dict[str, Any]:
    """The diagnostics of the module docstring for one set of rollouts.

    Args:
        fwd: the forward model of the rollouts.
        den5: their q = 5 denoiser.
        s2: the prediction noise the q = 5 rollout denoised with.
        truth: the world's images (S, T + 1, 40, 40).
        sims: the rollouts by name (S, T + 1, 40, 40); needs ``raw``, ``q=1``, ``q=5`` and
            ``q=5, s²=0``.
        cmds: the commands (T, 2) of every rollout (one command held).
    """
    import torch

    from anticipation.experiments.p1._ring_rotation import turn_rates

    n_s, steps, shape = truth.shape[0], truth.shape[1] - 1, truth.shape[2:]
    one = fwd.predict(truth[:, :-1].reshape(-1, *shape), np.tile(cmds[:1], (n_s * steps, 1)))
    one_step_frames = np.concatenate([truth[:, :1], one.numpy().reshape(n_s, steps, *shape)], 1)
    one_step_vanished = vanished_rate(obstacle_curve(one_step_frames, truth))

    def vanish_rate_of(frames: torch.Tensor) -> float:
        after = frames.numpy().reshape(n_s, steps, *shape)
        return vanished_rate(obstacle_curve(np.concatenate([truth[:, :1], after], 1), truth))

    per_step_floor = {
        "forward step from the truth": one_step_vanished,
        "forward step + q=5 denoiser from the truth": vanish_rate_of(
            den5.transform(one, prediction_noise=s2)
        ),
        "q=5 denoiser on the true image": vanish_rate_of(
            den5.transform(torch.from_numpy(truth[:, 1:].reshape(-1, *shape)), prediction_noise=s2)
        ),
    }
    by_size = {
        "one step from the truth": vanished_by_size(one_step_frames, truth),
        **{k: vanished_by_size(sims[k], truth) for k in ("raw", Q5, P1_LITERAL, "q=1")},
    }
    turn = turn_rates(truth, one_step_frames, {k: sims[k] for k in (Q5, P1_LITERAL)})
    kinds = {
        "one step from the truth": vanished_kinds(one_step_frames, truth),
        **{k: vanished_kinds(sims[k], truth) for k in ("raw", Q5, P1_LITERAL)},
    }
    # the q = 5 rollout's steps before denoising: the forward model applied to its own chain
    chain = sims[Q5][:, :-1].reshape(-1, *shape)
    pre = fwd.predict(chain, np.tile(cmds[:1], (chain.shape[0], 1))).numpy()
    pre = np.concatenate([truth[:, :1], pre.reshape(n_s, steps, *shape)], axis=1)
    return {
        "one_step_vanished_rate": one_step_vanished,
        "per_step_vanished_rate": per_step_floor,
        "vanished_by_blob_size": by_size,
        "vanished_kinds": kinds,
        "q5_faded_where": faded_where(pre, sims[Q5], truth),
        "rotation_deg": turn,
    }


def describe(scale: str, steps: int, measured: dict[str, Any]) -> str:
    """The report's notes of ``p1.fig7``: the set-up and what the diagnostics say."""
    floor, kinds = measured["per_step_vanished_rate"], measured["vanished_kinds"]
    fade_where, turn = measured["q5_faded_where"], measured["rotation_deg"]
    one = kinds["one step from the truth"]
    lead = turn["lead_at_step"][Q5].get(str(steps), float("nan"))
    return (
        f"{measured['n_starts']} start poses in the four training arenas; scale {scale}. "
        f"The denoisers choose units with the forward model's measured prediction noise "
        f"s² = {measured['prediction_noise']:.4f} per pixel (held-out one-step error in "
        f"non-blank patches); '{P1_LITERAL}' is q = 5 with P1's choice taken literally "
        "(s² = 0). "
        "Diagnostic: one forward step from each true image (no chaining, no denoiser) "
        f"already loses {measured['one_step_vanished_rate']:.0%} of the obstacles per step, so "
        "the chained rollouts' vanish rate is bounded by the forward model, not the denoiser. "
        "'per_step_vanished_rate' adds the q = 5 denoiser after that step "
        f"({floor['forward step + q=5 denoiser from the truth']:.0%}) and the "
        "denoiser alone on the true images "
        f"({floor['q=5 denoiser on the true image']:.0%}). "
        "'vanished_kinds' says why: of the true obstacles after one step from the truth, "
        f"{one['faded']:.1%} faded (prediction below {THRESHOLD} around the centroid) and "
        f"{one['merged_or_moved']:.1%} were dark in the "
        "prediction but merged with a neighbour or moved beyond the gate; for the q = 5 "
        f"rollout {kinds[Q5]['faded']:.1%} and {kinds[Q5]['merged_or_moved']:.1%}; of its "
        f"faded ones, {fade_where['faded_in_forward_step']:.1%} of all true obstacles "
        "were already below the threshold in the forward prediction and "
        f"{fade_where['erased_by_denoiser']:.1%} were erased by the denoiser "
        "('q5_faded_where'). "
        "'vanished_by_blob_size' splits the vanish rates by the true blob's area (the "
        "small blobs are far bricks, and bricks entering or leaving the image at its "
        "border, which no forward model can predict from one image). 'rotation_deg': the "
        f"world turns {turn['per_step']['world']:.2f}° per step, one forward step from a "
        f"true image {turn['per_step']['one forward step from the truth']:.2f}°, the q = 5 "
        f"rollout {turn['per_step'][Q5]:.2f}° (ahead of the world by "
        f"{lead:.1f}° at step {steps}): "
        "a mental turn that is too fast moves blobs past the matching gate although they "
        "stay distinct."
    )
