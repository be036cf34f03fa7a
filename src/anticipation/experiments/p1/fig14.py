"""P1 Fig. 14: an obstacle emerging out of noise, counted per prediction step versus q (P1 §4.2).

P1 §4.2: in a failed classification "a new obstacle appeared out of noise, transforming a passage
into a dead end" (Fig. 14); "if q was too large, denoising was insufficient: new obstacles
appeared occasionally" (Fig. 15).

Protocol. Random start poses (this module's seed) in the four *training arenas*, never the 16
Fig. 11 set-ups: inside 80 % of the border's ellipse, 0.3-0.9 m clear of the bricks. From each,
the world (no wheel-speed noise) renders ``STEPS`` intervals of the avoidance's left turn
(−30, 30) mm/s (a sequence touching a brick is replaced by the next pose); from the first image
only, each training run's anticipator simulates the same turn with the denoiser of each q in
:data:`Q_PER_SCALE` (units chosen with the measured prediction noise, the pipeline's default).

Obstacles are ``p1_fig7``'s blobs (:func:`~anticipation.experiments.p1.fig7.blob_table`: pixels
≥ 0.5, 8-connected, ≥ 2 px). A predicted blob at step t ≥ 1 has *emerged out of noise* when no
obstacle pixel lies within ``GATE_PX`` (5 px) of its centroid, neither in the world's image at
step t nor in the mental image at step t − 1. Blobs running ahead of the world's rotation keep a
predecessor, a brick entering the view a few pixels off has true pixels nearby; neither counts
(pixels, not centroids: a brick's centroid can lie over 5 px from its edge). Reported per q:
emerged blobs per step (mean over starts and steps, min/max over training runs), those within
``NEAR_PX`` (20 px, the avoidance's "passage" distance) of the robot's centre, the *spurious*
blobs per step of the one-to-one matching (:func:`~anticipation.experiments.p1.fig7.match_blobs`,
which also counts blobs moved past the gate), and predicted and true blobs per image.

Target (P1 states only the pattern): the emerged-blob rate at the largest q measured is higher
than at every q in 1..5 measured.
"""

from __future__ import annotations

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
from anticipation.experiments.p1 import _judgments as J
from anticipation.sensing.obstacles import THRESHOLD, blob_table, match_blobs

ID = "p1.fig14"
TURN = (-30.0, 30.0)
"""The avoidance's left turn (P1 §4.2), mm/s."""
STEPS = {"tiny": 8, "quick": 30, "paper": 30}
"""Prediction steps per rollout (30 steps of the turn are about one full revolution)."""
STARTS = {"tiny": 2, "quick": 16, "paper": 32}
"""Start poses: emerging obstacles are rare ("occasionally", P1 §4.2), so twice p1.fig7's."""
Q_PER_SCALE = {"tiny": [1, 5, 20], "quick": [1, 5, 20, 40], "paper": [1, 2, 3, 5, 8, 12, 20, 40]}
DENOISER_RUNS = {"tiny": 1, "quick": 1, "paper": None}
"""Denoiser trainings per q (``None``: all of the scale's, P1's six combinations at paper)."""
GATE_PX = 5.0
NEAR_PX = 20.0
GOOD_RANGE = (1, 5)


def true_turns(ctx: RunContext) -> tuple[np.ndarray, tuple[float, float]]:
    """The world's images (S, T + 1, 40, 40) of the turn, and the retina's robot centre."""
    from anticipation.sensing.retina import Retina
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene, shipped_scene_paths
    from anticipation.world.validation import spin_start_poses

    n, steps = STARTS[ctx.scale], STEPS[ctx.scale]

    def build(tmp):
        rng = np.random.default_rng(ctx.seed_for(ID, "starts"))
        paths = shipped_scene_paths("p1-train")
        seqs, centre = [], None
        for i in range(n):
            scene = load_scene(paths[i % len(paths)])
            world = PioneerWorld(scene, seed=ctx.seed_for(ID, "world", i), speed_noise_mm_s=0.0)
            retina = Retina(world.camera)
            centre = retina.robot_center
            for pose in spin_start_poses(scene, rng, 50):
                world.reset(pose)
                frames = [retina.process(world.observe())]
                for _ in range(steps):
                    if world.step(*TURN).contact:
                        break
                    frames.append(retina.process(world.observe()))
                if len(frames) == steps + 1 and (np.asarray(frames[0]) >= 0.5).sum() > 4:
                    seqs.append(np.stack(frames))
                    break
        np.savez(tmp / "truth.npz", truth=np.stack(seqs).astype(np.float32), centre=centre)

    art = ctx.artifact(f"{ID}-truth", {"n": n, "turn": TURN, "steps": steps, "v": 1}, build)
    data = np.load(art / "truth.npz")
    return data["truth"], (float(data["centre"][0]), float(data["centre"][1]))


def _dark_near(image: np.ndarray, cents: np.ndarray) -> np.ndarray:
    """For each centroid (K, 2): does ``image`` have an obstacle pixel within ``GATE_PX``?"""
    from scipy import ndimage

    dark = np.asarray(image) >= THRESHOLD
    if not (len(cents) and dark.any()):
        return np.zeros(len(cents), dtype=bool)
    dist = ndimage.distance_transform_edt(~dark)  # to the nearest obstacle pixel
    r, c = np.clip(np.rint(cents).astype(int), 0, np.array(dark.shape) - 1).T
    return dist[r, c] <= GATE_PX


def count_emerged(pred: np.ndarray, truth: np.ndarray, centre: tuple[float, float]) -> dict:
    """Emerged and spurious blobs of rollouts ``pred`` against ``truth`` (both (S, T + 1, 40, 40)).

    Returns:
        ``emerged`` (S, T) counts at steps 1..T, ``emerged_near`` (S, T) those within
        ``NEAR_PX`` of ``centre``, ``spurious`` (S, T) of the one-to-one matching, ``blobs``
        (S, T) all predicted blobs, and
        ``events``: ``(start, step, row, col)`` of every emerged blob.
    """
    s_n, t_n = pred.shape[0], pred.shape[1] - 1
    out = {k: np.zeros((s_n, t_n)) for k in ("emerged", "emerged_near", "spurious", "blobs")}
    events = []
    for s in range(s_n):
        for t in range(1, t_n + 1):
            cents = blob_table(pred[s, t])[0]
            true = blob_table(truth[s, t])[0]
            new = ~_dark_near(truth[s, t], cents) & ~_dark_near(pred[s, t - 1], cents)
            dist = np.linalg.norm(cents - np.asarray(centre), axis=1).reshape(-1)
            out["emerged"][s, t - 1] = new.sum()
            out["emerged_near"][s, t - 1] = (new & (dist <= NEAR_PX)).sum()
            out["spurious"][s, t - 1] = match_blobs(cents, true)["spurious"]
            out["blobs"][s, t - 1] = len(cents)
            events += [(s, t, float(r), float(c)) for r, c in cents[new]]
    out["events"] = events
    return out


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    truth, centre = true_turns(ctx)
    qs = Q_PER_SCALE[ctx.scale]
    steps = truth.shape[1] - 1
    cmds = np.tile(np.array(TURN, np.float32), (steps, 1))
    per_q: dict[int, list[dict]] = {}
    example = None
    for q in qs:
        per_q[q] = []
        for tr in J.training_runs(ctx, q=q, denoiser_runs=DENOISER_RUNS[ctx.scale]):
            pred = J.load_run(tr).rollout(truth[:, 0], cmds).numpy()
            c = count_emerged(pred, truth, centre)
            per_q[q].append(c)
            near = [e for e in c["events"] if np.hypot(*np.subtract(e[2:], centre)) <= NEAR_PX]
            key = (bool(near), q)  # prefer one near the robot, then the largest q
            if c["events"] and (example is None or key > example[0]):
                example = (key, tr.label, pred, (near or c["events"])[0])
    summary = {
        k: J.min_mean_max([[float(c[k].mean()) for c in per_q[q]] for q in qs], 1)
        for k in ("emerged", "emerged_near", "spurious", "blobs")
    }
    rate = dict(zip(qs, summary["emerged"]["mean"], strict=True))
    true_blobs = float(np.mean([len(blob_table(f)[0]) for f in truth[:, 1:].reshape(-1, 40, 40)]))
    good = [q for q in qs if GOOD_RANGE[0] <= q <= GOOD_RANGE[1]]
    top = max(qs)
    meets = bool(good) and top not in good and all(rate[top] > rate[q] for q in good)
    table = [
        {
            "q": q,
            "emerged blobs per step (mean)": summary["emerged"]["mean"][i],
            f"emerged within {NEAR_PX:g} px per step": summary["emerged_near"]["mean"][i],
            "spurious blobs per step (one-to-one)": summary["spurious"]["mean"][i],
            "emerged blobs in total": int(sum(len(c["events"]) for c in per_q[q])),
            "predicted / true blobs per image": f"{summary['blobs']['mean'][i]:.2f} / "
            f"{true_blobs:.2f}",
        }
        for i, q in enumerate(qs)
    ]
    figures = [_curves(ctx, qs, summary), _sequence(ctx, example, truth, centre)]
    return ExperimentResult(
        id=ID,
        title="P1 Fig. 14: obstacles emerging out of noise, per prediction step versus q",
        values={
            "q": qs,
            "n_starts": int(truth.shape[0]),
            "steps": steps,
            "runs_per_q": len(per_q[qs[0]]),
            "per_step": summary,
            "true_blobs_per_image": true_blobs,
        },
        paper={"large_q": "new obstacles appear occasionally", "good_q": "1..5"},
        targets=[
            Target(
                f"emerged blobs per step at the largest q measured (q = {top}) higher than at "
                f"every q in {GOOD_RANGE[0]}..{GOOD_RANGE[1]} measured",
                {
                    "per step": {f"q={q}": rate[q] for q in qs},
                    "in total": {f"q={q}": sum(len(c["events"]) for c in per_q[q]) for q in qs},
                },
                meets,
                paper="large q: new obstacles appear (Fig. 14, Fig. 15 right)",
            )
        ],
        figures=figures,
        tables={"emerging obstacles per q": table},
        notes=f"{truth.shape[0]} start poses in the training arenas (not the Fig. 11 set-ups), "
        f"{steps} steps of the turn {TURN} mm/s each, {len(per_q[qs[0]])} training run(s) per q; "
        f"scale {ctx.scale}. Definitions in the module docstring.",
    )


def _curves(ctx: RunContext, qs: list[int], summary: dict) -> Figure:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3))
    m = np.array(summary["emerged"]["mean"])
    err = [m - np.array(summary["emerged"]["min"]), np.array(summary["emerged"]["max"]) - m]
    ax.errorbar(qs, m, yerr=err, fmt="o-", ms=3, capsize=2, label="emerged")
    ax.plot(qs, summary["emerged_near"]["mean"], "s--", ms=3, label=f"emerged ≤ {NEAR_PX:g} px")
    ax.plot(qs, summary["spurious"]["mean"], "^:", ms=3, label="spurious (one-to-one)")
    ax.set(xlabel="q (principal components)", ylabel="blobs per prediction step")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return Figure(
        ctx.save_figure(fig, "p1_fig14_emerging_vs_q.png"),
        "Obstacles emerging out of noise in rollouts of a turn from training-arena poses: "
        "emerged blobs per step versus q (mean over runs, bars min/max), those near the robot, "
        "and all spurious blobs of the one-to-one matching. P1: too large a q lets new "
        "obstacles appear.",
    )


def _sequence(ctx: RunContext, example: Any, truth: np.ndarray, centre: Any) -> Figure:
    key, label, pred, (s, t, r, c) = example or ((False, None), "", truth, (0, 1, None, None))
    q = key[1]
    cols = list(range(max(t - 3, 0), min(t + 3, truth.shape[1] - 1) + 1))
    rows = [[J.annotate(seq[s, k], centre) for k in cols] for seq in (pred, truth)]
    if r is not None:  # a red ring around the emerged blob
        a, rad = np.meshgrid(np.linspace(0, 2 * np.pi, 90), [2.8, 3.0, 3.2])
        rr = np.clip(np.rint((r + 0.5 + rad * np.cos(a)) * 8).astype(int), 0, 319)
        cc = np.clip(np.rint((c + 0.5 + rad * np.sin(a)) * 8).astype(int), 0, 319)
        rows[0][cols.index(t)][rr, cc] = (220, 0, 0)
    path, rel = ctx.figure_path("p1_fig14_sequence.png")
    head = "no emerged blob" if example is None else f"{label} q = {q}"
    J.save_strip(path, rows, [head, "world"], [[f"step {k}" for k in cols]] * 2)
    return Figure(
        rel,
        "P1 Fig. 14 showed an obstacle emerging out of noise. Here: the mental images around the "
        "first emerged blob (red ring) at the largest q where one occurred, one within "
        f"{NEAR_PX:g} px of the robot if any (top); the world's images below.",
    )


EXPERIMENT = register(
    Experiment(id=ID, paper="p1", title="P1 Fig. 14: obstacles emerging out of noise", run=run)
)
