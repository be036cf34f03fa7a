"""P1 Fig. 7: a simulated turn with and without denoising, against the world's true images.

From start poses in the four training arenas (random clear poses, seeded), the robot's true
images under 20 intervals of the turn (v_L, v_R) = (25, −25) mm/s are rendered by the simulated
world (no wheel-speed noise, so the truth is exactly the commanded movement). From the first true
image only, the anticipator of training run 0 simulates the same 20 steps raw (forward model
only) and with the patch denoiser for q = 0, 1, 5 and 20 (denoiser run 0 for each q).

Errors to the truth at each step:

* **pixel level**: mean squared error over the image; "image unchanged" (the start image kept)
  is the baseline;
* **obstacle level**: obstacles are the 8-connected blobs of pixels ≥ 0.5 with at least
  ``MIN_BLOB_PX`` pixels; predicted and true blobs are matched one-to-one by centroid
  (Hungarian assignment, gate ``GATE_PX``); a true blob without a partner has *vanished*
  (faded, or merged into a neighbour), a predicted blob without one is *spurious*; matched
  pairs give the centroid error. The retina's values are bimodal (quick-scale exploration
  frames: median 0.04, 90 % of pixels below 0.24, obstacle pixels at 1.0), so the threshold
  hardly matters: blobs per frame were 6.20, 6.12, 6.05 and 5.97 at 0.3, 0.4, 0.5 and 0.6.

The denoisers choose their units with the forward model's prediction noise s² measured on the
held-out exploration intervals (``PatchDenoiser.prediction_noise``); the q = 5 rollout with
P1's choice taken literally (s² = 0) is shown beside it as ``q=5, s²=0``.

Diagnostics: the same obstacle-level score for one forward step from every *true* image (no
chaining, no denoiser), ``one_step_vanished_rate``: what the forward model alone loses per step;
and ``rotation_deg``, how fast the world, one forward step and the rollouts turn
(:mod:`~anticipation.experiments.p1._ring_rotation`).

Measured at paper scale (seed 0, forward run 0, denoiser run 0, 16 starts): s² = 0.0119; q = 5
step-20 MSE 0.128 (s² = 0: 0.197; unchanged 0.096; raw 0.328); vanished or merged 38.8 % (s² = 0:
47.0 %). With s² the bricks stay separate blobs for all 20 steps (s² = 0: they smear into a ring
after about 10), but the world turns 10.06° per step and the rollout 11.01°, 19° ahead of it at
step 20 (~5 px at the ring's radius, the matching gate), so from about step 13 on blobs count as
vanished while still distinct. One forward step from a true image turns 10.56°; from the same
images blurred by σ = 0.5, 0.7 and 1.0 px it turns 10.83°, 11.09° and 11.41° (scratch
measurement, median over the 320 steps): the forward model turns blurred blobs faster, and the
denoised predictions stay slightly blurred. Run 0 retrained on 2026-12-17 (same seed; the fused
backward pass of the training rounds differently): q = 5 step-20 MSE 0.131 (s² = 0: 0.210),
vanished 40.5 %; one step from the true images loses 11.5 %, 11.4 % with the q = 5 denoiser after
it, the denoiser alone on the true images 2.9 %; of the rollout's faded obstacles 15.3 % (of all
true ones) were gone in the forward prediction, 1.8 % were erased by the denoiser. Quick scale
(seed 0; ``q5_faded_where``, ``per_step_vanished_rate``): 27.3 % of the true obstacles over the 20
steps were already below the threshold in the forward prediction from the chain's previous image,
0.7 % were erased by the denoiser; one forward step from the *true* images loses 14.9 % (42 % of
the 2–7 px blobs), 15.8 % with the q = 5 denoiser after it, and the denoiser alone, on the true
images, 4.9 %: at both scales every step of the chain loses more than the 20-step target allows.
The loss is the forward model's in turns: one step from the true images of other commands (same
model, 8 starts, scratch measurement) loses 12.8 % at (20, −20), an exploration command, 15.9 % at
(30, −30), 18.5 % at (40, −40), but 3.1 % driving straight at (40, 40) and 9.9 % on the curve (60,
20); at (40, −40) the model turns 12.0° per step against the world's 16.2° (at (20, −20) 8.7°
against 8.1°).

Targets (issue 4): with q = 5 the denoised rollout is closer to the truth at step 20 than the raw
one and than "image unchanged"; over 20 steps at most one true obstacle in ten vanishes or
merges.
"""

from __future__ import annotations

from collections.abc import Iterator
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
from anticipation.experiments.p1._judgments import save_gif
from anticipation.sensing.obstacles import (  # noqa: F401  (re-exported for older imports)
    GATE_PX,
    MIN_BLOB_PX,
    THRESHOLD,
    _gated_pairs,
    blob_table,
    blobs,
    match_blobs,
)

ID = "p1.fig7"
TURN = (25.0, -25.0)
STEPS = 20
QS = (0, 1, 5, 20)
STARTS = {"tiny": 2, "quick": 8, "paper": 16}
VANISH_TARGET = 0.1
P1_LITERAL = "q=5, s²=0"
"""The q = 5 rollout with P1's unit choice taken literally (``prediction_noise`` = 0)."""


SIZE_CLASSES = ((2, 8, "2-7 px"), (8, 16, "8-15 px"), (16, 10**6, ">= 16 px"))
"""Blob-area classes (retina pixels) of the per-size vanish diagnostic."""


def _true_blobs_matched(pred: np.ndarray, truth: np.ndarray) -> Iterator[tuple[Any, ...]]:
    """Per start s and step t = 1..T: ``(s, t, centroids, areas, found)`` of the true blobs.

    ``found`` marks the true blobs matched by a predicted one (as in :func:`match_blobs`).
    """
    for s in range(pred.shape[0]):
        for t in range(1, pred.shape[1]):
            cents, sizes = blob_table(truth[s, t])
            found = np.zeros(len(cents), dtype=bool)
            found[_gated_pairs(blobs(pred[s, t]), cents)[0]] = True
            yield s, t, cents, sizes, found


def vanished_by_size(pred: np.ndarray, truth: np.ndarray) -> dict[str, dict[str, float]]:
    """Share of true blobs left unmatched, per blob area class, over steps 1..T of all starts.

    ``pred``, ``truth``: (S, T + 1, 40, 40). Same matching as :func:`match_blobs`; far bricks
    are the small blobs, so this separates "far obstacles fade" from "near ones merge".
    """
    counts = {name: [0, 0] for _, _, name in SIZE_CLASSES}
    for _, _, _, sizes, found in _true_blobs_matched(pred, truth):
        for lo, hi, name in SIZE_CLASSES:
            sel = (sizes >= lo) & (sizes < hi)
            counts[name][0] += int(sel.sum())
            counts[name][1] += int((sel & ~found).sum())
    return {
        name: {"true_blobs": n, "vanished_fraction": v / n if n else None}
        for name, (n, v) in counts.items()
    }


def _faded_at(image: np.ndarray, r: int, c: int) -> bool:
    """``image`` stays below ``THRESHOLD`` within 2 px of pixel (r, c): nothing dark is there."""
    return bool(image[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3].max() < THRESHOLD)


def vanished_kinds(pred: np.ndarray, truth: np.ndarray) -> dict[str, float | int]:
    """Why true blobs went unmatched, over steps 1..T of all starts: *faded* or *merged*.

    ``pred``, ``truth``: (S, T + 1, 40, 40). A true blob left unmatched (as in
    :func:`match_blobs`) has *faded* when the prediction stays below ``THRESHOLD`` within 2 px
    of its centroid; otherwise the prediction is dark there but its blob did not match: it
    merged with a neighbour (one predicted blob for two true ones, its centroid between them)
    or moved more than ``GATE_PX``.
    """
    faded = merged = total = 0
    for s, t, cents, _, found in _true_blobs_matched(pred, truth):
        total += len(cents)
        for r, c in np.rint(cents[~found]).astype(int):
            if _faded_at(pred[s, t], r, c):
                faded += 1
            else:
                merged += 1
    n = max(total, 1)
    return {"true_blobs": total, "faded": faded / n, "merged_or_moved": merged / n}


def faded_where(pre: np.ndarray, post: np.ndarray, truth: np.ndarray) -> dict[str, float | int]:
    """In a denoised rollout, did a faded obstacle fade in the forward step or in the denoiser?

    ``post``: the rollout (S, T + 1, 40, 40); ``pre``: the same steps before denoising (the
    forward model's prediction from ``post[:, t − 1]``; ``pre[:, 0]`` unused); ``truth``: the
    world's images. For every true blob at steps 1..T that :func:`vanished_kinds` counts as
    *faded* (``post`` below ``THRESHOLD`` within 2 px of its centroid), it is *lost in the
    forward step* when ``pre`` is below ``THRESHOLD`` there too, and *erased by the denoiser*
    when ``pre`` was still dark there. Fractions of all true blobs.
    """
    fwd = den = total = 0
    for s, t, cents, _, found in _true_blobs_matched(post, truth):
        total += len(cents)
        for r, c in np.rint(cents[~found]).astype(int):
            if not _faded_at(post[s, t], r, c):
                continue  # dark in the rollout: merged or moved, not faded
            if _faded_at(pre[s, t], r, c):
                fwd += 1
            else:
                den += 1
    n = max(total, 1)
    return {"true_blobs": total, "faded_in_forward_step": fwd / n, "erased_by_denoiser": den / n}


def _turn_rates(
    truth: np.ndarray, one_step: np.ndarray, rollouts: dict[str, np.ndarray]
) -> dict[str, Any]:
    """How fast the world, one forward step and the chained rollouts turn (degrees).

    ``per_step``: median over starts of the mean rotation per step
    (:func:`~anticipation.experiments.p1._ring_rotation.step_rotations`); ``lead_at_step``: how far
    each rollout has turned beyond the world at steps 5, 10, 15 and 20 (median over starts). A
    lead of about 20° at the ring's radius of ~15 px is ~5 px, the matching gate: from there
    on, blobs that stay distinct still count as vanished.
    """
    from anticipation.experiments.p1._ring_rotation import lead_deg, rotation_deg, step_rotations

    def rate(frames: np.ndarray) -> float:
        return float(np.median(step_rotations(frames).mean(axis=1)))

    # one_step[:, t + 1] is predicted from truth[:, t]: measured against the image it came from
    from_truth = np.array(
        [
            [rotation_deg(truth[i, t], one_step[i, t + 1]) for t in range(truth.shape[1] - 1)]
            for i in range(truth.shape[0])
        ]
    )
    checkpoints = [t for t in (5, 10, 15, 20) if t < truth.shape[1]]
    return {
        "per_step": {
            "world": rate(truth),
            "one forward step from the truth": float(np.median(from_truth.mean(axis=1))),
            **{k: rate(v) for k, v in rollouts.items()},
        },
        "lead_at_step": {
            k: dict(
                zip(map(str, checkpoints), lead_deg(v, truth)[checkpoints].tolist(), strict=True)
            )
            for k, v in rollouts.items()
        },
    }


def true_turns(ctx: RunContext, n_starts: int) -> np.ndarray:
    """The world's images (S, STEPS + 1, 40, 40) of the turn from ``n_starts`` start poses."""
    from anticipation.sensing.retina import Retina
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene, shipped_scene_paths
    from anticipation.world.validation import spin_start_poses

    def build(tmp):
        rng = np.random.default_rng(ctx.seed_for(ID, "starts"))
        paths = shipped_scene_paths("p1-train")
        seqs = []
        for i in range(n_starts):
            scene = load_scene(paths[i % len(paths)])
            world = PioneerWorld(scene, seed=ctx.seed_for(ID, "world", i), speed_noise_mm_s=0.0)
            retina = Retina(world.camera)
            for pose in spin_start_poses(scene, rng, 50):
                world.reset(pose)
                frames = [retina.process(world.observe())]
                for _ in range(STEPS):
                    if world.step(*TURN).contact:
                        break
                    frames.append(retina.process(world.observe()))
                if len(frames) == STEPS + 1 and (np.asarray(frames[0]) >= THRESHOLD).sum() > 4:
                    seqs.append(np.stack(frames))
                    break
        np.save(tmp / "truth.npy", np.stack(seqs).astype(np.float32))

    art = ctx.artifact("p1-fig7-truth", {"n": n_starts, "turn": TURN, "steps": STEPS}, build)
    return np.load(art / "truth.npy")


def _obstacle_curve(pred: np.ndarray, truth: np.ndarray) -> dict[str, list[float]]:
    keys = ("true", "pred", "vanished", "spurious", "matched", "centroid_err_sum")
    per_step = {k: np.zeros(pred.shape[1]) for k in keys}
    for s in range(pred.shape[0]):
        for t in range(pred.shape[1]):
            m = match_blobs(blobs(pred[s, t]), blobs(truth[s, t]))
            for k in keys:
                per_step[k][t] += m[k]
    tot = np.maximum(per_step["true"], 1)
    return {
        "count_true": per_step["true"].tolist(),
        "count_pred": per_step["pred"].tolist(),
        "vanished_fraction": (per_step["vanished"] / tot).tolist(),
        "spurious_per_true": (per_step["spurious"] / tot).tolist(),
        "centroid_err_px": (
            per_step["centroid_err_sum"] / np.maximum(per_step["matched"], 1)
        ).tolist(),
        "vanished_total": float(per_step["vanished"][1:].sum()),
        "true_total": float(per_step["true"][1:].sum()),
    }


def run(ctx: RunContext) -> ExperimentResult:
    """Simulate the turn raw and denoised and score it against the truth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.registry import load_forward_model
    from anticipation.simulate.rollout import Anticipator

    truth = true_turns(ctx, STARTS[ctx.scale])
    fwd = load_forward_model(pipe.p1_forward(ctx, run=0))
    cmds = np.tile(np.array(TURN, np.float32), (STEPS, 1))
    start = truth[:, 0]
    s2 = pipe.prediction_noise(ctx, run=0)
    sims: dict[str, np.ndarray] = {"raw": Anticipator(fwd).rollout(start, cmds).numpy()}
    for q in QS:
        den = PatchDenoiser.load(pipe.p1_denoiser(ctx, run=0, q=q))
        den.prediction_noise = s2
        sims[f"q={q}"] = Anticipator(fwd, den).rollout(start, cmds).numpy()
        if q == 5:  # P1's Algorithm 1 literally: line 6 as if the prediction were clean
            den.prediction_noise = 0.0
            sims[P1_LITERAL] = Anticipator(fwd, den).rollout(start, cmds).numpy()
            den.prediction_noise = s2
            den5 = den  # for the per-step diagnostics below
    sims["unchanged"] = np.repeat(start[:, None], STEPS + 1, axis=1)
    pixel = {k: ((v - truth) ** 2).mean(axis=(0, 2, 3)).tolist() for k, v in sims.items()}
    obstacle = {k: _obstacle_curve(v, truth) for k, v in sims.items()}
    q5 = "q=5"
    vanish_rate = obstacle[q5]["vanished_total"] / max(obstacle[q5]["true_total"], 1.0)
    # Diagnostic: one forward step from every *true* image (no chaining, no denoiser): how many
    # obstacles the forward model alone loses per step, a floor for the chained rollouts.
    n_s = truth.shape[0]
    one = fwd.predict(
        truth[:, :-1].reshape(-1, *truth.shape[2:]), np.tile(cmds[:1], (n_s * STEPS, 1))
    )
    one_step_frames = np.concatenate(
        [truth[:, :1], one.numpy().reshape(n_s, STEPS, *truth.shape[2:])], axis=1
    )
    one_step = _obstacle_curve(one_step_frames, truth)
    one_step_vanished = one_step["vanished_total"] / max(one_step["true_total"], 1.0)

    # The same with the q = 5 denoiser after the step, and the denoiser alone on the true
    # images: the per-step losses of the anticipation step and of the denoiser by itself.
    def vanish_rate_of(frames: torch.Tensor) -> float:
        steps = frames.numpy().reshape(n_s, STEPS, *truth.shape[2:])
        c = _obstacle_curve(np.concatenate([truth[:, :1], steps], axis=1), truth)
        return c["vanished_total"] / max(c["true_total"], 1.0)

    per_step_floor = {
        "forward step from the truth": one_step_vanished,
        "forward step + q=5 denoiser from the truth": vanish_rate_of(den5.transform(one)),
        "q=5 denoiser on the true image": vanish_rate_of(
            den5.transform(torch.from_numpy(truth[:, 1:].reshape(-1, *truth.shape[2:])))
        ),
    }
    by_size = {
        "one step from the truth": vanished_by_size(one_step_frames, truth),
        **{k: vanished_by_size(sims[k], truth) for k in ("raw", q5, P1_LITERAL, "q=1")},
    }
    turn = _turn_rates(truth, one_step_frames, {k: sims[k] for k in (q5, P1_LITERAL)})
    kinds = {
        "one step from the truth": vanished_kinds(one_step_frames, truth),
        **{k: vanished_kinds(sims[k], truth) for k in ("raw", q5, P1_LITERAL)},
    }
    # the q = 5 rollout's steps before denoising: the forward model applied to its own chain
    chain = sims[q5][:, :-1].reshape(-1, *truth.shape[2:])
    pre = fwd.predict(chain, np.tile(cmds[:1], (chain.shape[0], 1))).numpy()
    pre = np.concatenate([truth[:, :1], pre.reshape(n_s, STEPS, *truth.shape[2:])], axis=1)
    fade_where = faded_where(pre, sims[q5], truth)
    # ---- figures: strip, GIF, curves
    rows = [
        ("world (truth)", truth[0]),
        ("raw", sims["raw"][0]),
        ("q=5, s²=0 (P1)", sims[P1_LITERAL][0]),
        ("denoised q=5", sims[q5][0]),
    ]
    cols = list(range(0, STEPS + 1, 2))
    fig, axes = plt.subplots(len(rows), len(cols), figsize=(1.1 * len(cols), 1.25 * len(rows)))
    for r, (name, seq) in enumerate(rows):
        for c, t in enumerate(cols):
            ax = axes[r, c]
            ax.imshow(np.clip(seq[t], 0, 1), cmap="gray_r", vmin=0, vmax=1)
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(f"{t}", fontsize=8)
        axes[r, 0].set_ylabel(name, fontsize=7)
    fig.suptitle(f"turn (25, −25) mm/s, steps 0..{STEPS}", fontsize=9)
    fig.tight_layout()
    strip_rel = ctx.save_figure(fig, "p1_fig7_strip.png", dpi=110)
    gif_path, gif_rel = ctx.figure_path("p1_fig7.gif")
    frames = []
    for t in range(STEPS + 1):
        row = np.concatenate(
            [np.pad(np.clip(seq[t], 0, 1), 2, constant_values=0.5) for _, seq in rows], axis=1
        )
        big = np.kron(1.0 - row, np.ones((4, 4)))
        frames.append((big * 255).astype(np.uint8))
    # the project's one GIF writer: 0.4 s per frame (imageio's duration is in ms), atomic
    save_gif(gif_path, frames, seconds_per_frame=0.4)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    steps = np.arange(STEPS + 1)
    for k in sims:
        style = "--" if k in ("raw", "unchanged") else "-"
        axes[0].plot(steps, pixel[k], style, label=k)
        axes[1].plot(steps, obstacle[k]["vanished_fraction"], style, label=k)
        axes[2].plot(steps, obstacle[k]["spurious_per_true"], style, label=k)
    axes[0].set_ylabel("pixel MSE to truth")
    axes[0].set_yscale("log")
    axes[1].set_ylabel("vanished / merged obstacles (fraction)")
    axes[2].set_ylabel("spurious obstacles per true one")
    for ax in axes:
        ax.set_xlabel("prediction step")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    curve_rel = ctx.save_figure(fig, "p1_fig7_errors.png", dpi=110)
    table = []
    for k in sims:
        o = obstacle[k]
        table.append(
            {
                "rollout": k,
                "pixel MSE step 1": pixel[k][1],
                "pixel MSE step 10": pixel[k][10],
                "pixel MSE step 20": pixel[k][STEPS],
                "vanished/merged over 20 steps": o["vanished_total"] / max(o["true_total"], 1),
                "spurious per true (step 20)": o["spurious_per_true"][STEPS],
                "centroid error px (step 20)": o["centroid_err_px"][STEPS],
                "blobs true/pred (step 20)": f"{o['count_true'][STEPS]:.0f}/"
                f"{o['count_pred'][STEPS]:.0f}",
            }
        )
    closer = pixel[q5][STEPS] < pixel["raw"][STEPS] and pixel[q5][STEPS] < pixel["unchanged"][STEPS]
    return ExperimentResult(
        id=ID,
        title="P1 Fig. 7: a simulated turn (25, −25) raw and denoised vs the world",
        values={
            "n_starts": int(truth.shape[0]),
            "pixel_mse": pixel,
            "obstacle": obstacle,
            "q5_vanished_rate": vanish_rate,
            "prediction_noise": s2,
            "one_step_vanished_rate": one_step_vanished,
            "per_step_vanished_rate": per_step_floor,
            "vanished_by_blob_size": by_size,
            "vanished_kinds": kinds,
            "q5_faded_where": fade_where,
            "rotation_deg": turn,
        },
        targets=[
            Target(
                "q = 5: pixel MSE at step 20 below the raw rollout's and below 'image unchanged'",
                {k: pixel[k][STEPS] for k in ("q=5", "raw", "unchanged", P1_LITERAL)},
                closer,
                caveat="training run 0 only (one forward model, one denoiser)",
            ),
            Target(
                f"q = 5: at most {VANISH_TARGET:.0%} of true obstacles vanish or merge over 20 "
                "steps of the (25, −25) turn",
                vanish_rate,
                vanish_rate <= VANISH_TARGET,
                caveat="training run 0 only (one forward model, one denoiser)",
            ),
        ],
        figures=[
            Figure(
                strip_rel,
                "P1 Fig. 7 showed raw predictions turning to noise within a few "
                "steps and denoised ones staying clean. Here: the world's images (top), the raw "
                "rollout, the q = 5 rollout with P1's unit choice as if predictions were clean "
                "(s² = 0), and the q = 5 rollout with the measured prediction noise s², every "
                "second step.",
            ),
            Figure(gif_rel, "Animation of the same: truth | raw | s² = 0 | denoised (q = 5)."),
            Figure(
                curve_rel,
                "Errors to the truth per step, mean over start poses: pixel MSE, "
                "vanished/merged and spurious obstacles, for raw, q = 0, 1, 5, 20 and 'image "
                "unchanged'.",
            ),
        ],
        tables={"rollout errors": table},
        notes=(
            f"{truth.shape[0]} start poses in the four training arenas; scale {ctx.scale}. "
            f"The denoisers choose units with the forward model's measured prediction noise "
            f"s² = {s2:.4f} per pixel (held-out one-step error in non-blank patches); "
            f"'{P1_LITERAL}' is q = 5 with P1's choice taken literally (s² = 0). "
            "Diagnostic: one forward step from each true image (no chaining, no denoiser) "
            f"already loses {one_step_vanished:.0%} of the obstacles per step, so the chained "
            "rollouts' vanish rate is bounded by the forward model, not the denoiser. "
            "'per_step_vanished_rate' adds the q = 5 denoiser after that step "
            f"({per_step_floor['forward step + q=5 denoiser from the truth']:.0%}) and the "
            "denoiser alone on the true images "
            f"({per_step_floor['q=5 denoiser on the true image']:.0%}). "
            "'vanished_kinds' says why: of the true obstacles after one step from the truth, "
            f"{kinds['one step from the truth']['faded']:.1%} faded (prediction below "
            f"{THRESHOLD} around the centroid) and "
            f"{kinds['one step from the truth']['merged_or_moved']:.1%} were dark in the "
            "prediction but merged with a neighbour or moved beyond the gate; for the q = 5 "
            f"rollout {kinds[q5]['faded']:.1%} and {kinds[q5]['merged_or_moved']:.1%}; of its "
            f"faded ones, {fade_where['faded_in_forward_step']:.1%} of all true obstacles "
            "were already below the threshold in the forward prediction and "
            f"{fade_where['erased_by_denoiser']:.1%} were erased by the denoiser "
            "('q5_faded_where'). "
            "'vanished_by_blob_size' splits the vanish rates by the true blob's area (the "
            "small blobs are far bricks, and bricks entering or leaving the image at its "
            "border, which no forward model can predict from one image). 'rotation_deg': the "
            f"world turns {turn['per_step']['world']:.2f}° per step, one forward step from a "
            f"true image {turn['per_step']['one forward step from the truth']:.2f}°, the q = 5 "
            f"rollout {turn['per_step'][q5]:.2f}° (ahead of the world by "
            f"{turn['lead_at_step'][q5].get(str(STEPS), float('nan')):.1f}° at step {STEPS}): "
            "a mental turn that is too fast moves blobs past the matching gate although they "
            "stay distinct."
        ),
    )


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 Fig. 7: rollout of a turn raw vs denoised, pixel and obstacle errors",
        run=run,
    )
)
