"""P1 Fig. 14: an obstacle emerging out of noise, counted per prediction step versus q (P1 §4.2).

P1 §4.2: in a failed classification "a new obstacle appeared out of noise, transforming a passage
into a dead end" (Fig. 14); "if q was too large, denoising was insufficient: new obstacles
appeared occasionally" (Fig. 15).

Protocol. Random start poses (this module's seed) in the four *training arenas*, never the 16
Fig. 11 set-ups: inside 80 % of the border's ellipse, 0.3-0.9 m clear of the bricks. From each,
the world (no wheel-speed noise; :mod:`~anticipation.experiments.p1._truth`) renders ``steps``
intervals of the avoidance's left turn (−30, 30) mm/s (a sequence touching a brick is replaced
by the next pose); from the first image only, each training run's anticipator simulates the same
turn with the denoiser of each q of the config's ``qs`` (units chosen with the measured
prediction noise, the pipeline's default).

Obstacles are the blobs of :func:`anticipation.sensing.obstacles.blob_table` (pixels ≥ 0.5,
8-connected, ≥ 2 px). A predicted blob at step t ≥ 1 has *emerged out of noise*
(:func:`~anticipation.sensing.obstacles.count_emerged`) when no obstacle pixel lies within
``GATE_PX`` (5 px) of its centroid, neither in the world's image at
step t nor in the mental image at step t − 1. Blobs running ahead of the world's rotation keep a
predecessor, a brick entering the view a few pixels off has true pixels nearby; neither counts
(pixels, not centroids: a brick's centroid can lie over 5 px from its edge). Reported per q:
emerged blobs per step (mean over starts and steps, min/max over training runs), those within
``NEAR_PX`` (20 px, the avoidance's "passage" distance) of the robot's centre, the *spurious*
blobs per step of the one-to-one matching (:func:`~anticipation.sensing.obstacles.match_blobs`,
which also counts blobs moved past the gate), and predicted and true blobs per image.

Target (P1 states only the pattern): the emerged-blob rate at the largest q measured is higher
than at every q in 1..5 measured.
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
from anticipation.experiments.p1 import _judgments as J
from anticipation.experiments.p1 import _stages as S
from anticipation.experiments.p1._config import P1Config
from anticipation.sensing.obstacles import blob_table, count_emerged

ID = "p1.fig14"
NEAR_PX = 20.0
GOOD_RANGE = (1, 5)


@dataclasses.dataclass(frozen=True)
class Fig14Config(P1Config):
    """Sizes and protocol of P1 Fig. 14.

    Attributes:
        turn: the avoidance's left turn (P1 §4.2), mm/s.
        steps: prediction steps per rollout (30 steps of the turn are about one revolution).
        starts: start poses; emerging obstacles are rare ("occasionally", P1 §4.2), so twice
            ``p1.fig7``'s.
        qs: the denoisers' q values.
        denoiser_runs: denoiser trainings per q (``None``: all of the scale's, P1's six
            combinations at paper scale).
        near_px: "near the robot": within this distance of its centre (the avoidance's
            "passage" distance).
        good_range: P1's good range of q.
    """

    turn: tuple[float, float] = (-30.0, 30.0)
    steps: int = 30
    starts: int = 16
    qs: tuple[int, ...] = (1, 5, 20, 40)
    denoiser_runs: int | None = 1
    near_px: float = NEAR_PX
    good_range: tuple[int, int] = GOOD_RANGE

    PER_SCALE = {
        "tiny": {"steps": 8, "starts": 2, "qs": (1, 5, 20)},
        "quick": {},
        "paper": {"starts": 32, "qs": (1, 2, 3, 5, 8, 12, 20, 40), "denoiser_runs": None},
    }


def true_turns(ctx: RunContext, cfg: Fig14Config) -> tuple[np.ndarray, tuple[float, float]]:
    """The world's images (S, T + 1, 40, 40) of the turn, and the retina's robot centre."""
    from anticipation.experiments.p1._truth import arena_rollouts

    def build(tmp):
        rng = np.random.default_rng(ctx.seed_for(ID, "starts"))
        seeds = [ctx.seed_for(ID, "world", i) for i in range(cfg.starts)]
        truth, centre = arena_rollouts(rng, seeds, [cfg.turn], cfg.steps)
        np.savez(tmp / "truth.npz", truth=truth[:, 0], centre=centre)

    params = {"n": cfg.starts, "turn": cfg.turn, "steps": cfg.steps, "v": 1}
    data = np.load(ctx.artifact(f"{ID}-truth", params, build) / "truth.npz")
    return data["truth"], (float(data["centre"][0]), float(data["centre"][1]))


def measure(ctx: RunContext, cfg: Fig14Config) -> dict[str, Any]:
    """Roll the turn out for every q and training run and count the emerged blobs.

    Returns:
        ``truth``, ``centre``, ``qs``, ``per_q`` (q -> one :func:`count_emerged` per run),
        ``example`` (the emerged blob shown: ``(key, run label, rollout, event)`` or ``None``)
        and ``summary`` (per count: mean/min/max over runs of the per-step mean, per q).
    """
    truth, centre = true_turns(ctx, cfg)
    qs = list(cfg.qs)
    steps = truth.shape[1] - 1
    cmds = np.tile(np.array(cfg.turn, np.float32), (steps, 1))
    per_q: dict[int, list[dict]] = {}
    example = None
    for q in qs:
        per_q[q] = []
        for tr in J.training_runs(ctx, q=q, denoiser_runs=cfg.denoiser_runs):
            pred = J.load_run(tr).rollout(truth[:, 0], cmds).numpy()
            c = count_emerged(pred, truth, centre, cfg.near_px)
            per_q[q].append(c)
            near = [e for e in c["events"] if np.hypot(*np.subtract(e[2:], centre)) <= cfg.near_px]
            key = (bool(near), q)  # prefer one near the robot, then the largest q
            if c["events"] and (example is None or key > example[0]):
                example = (key, tr.label, pred, (near or c["events"])[0])
    summary = {
        k: J.min_mean_max([[float(c[k].mean()) for c in per_q[q]] for q in qs], 1)
        for k in ("emerged", "emerged_near", "spurious", "blobs")
    }
    return {
        "truth": truth,
        "centre": centre,
        "qs": qs,
        "per_q": per_q,
        "example": example,
        "summary": summary,
    }


def figures(ctx: RunContext, cfg: Fig14Config, measured: dict[str, Any]) -> list[Figure]:
    """Emerged blobs per step versus q, and the mental images around one emerged blob."""
    from anticipation.experiments.p1 import _emerging_figures as F

    truth, centre = measured["truth"], measured["centre"]
    return [
        F.curves(ctx, measured["qs"], measured["summary"], cfg.near_px),
        F.sequence(ctx, measured["example"], truth, centre, cfg.near_px),
    ]


def result(cfg: Fig14Config, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The target of the module docstring and the result."""
    truth, qs, per_q, summary = (measured[k] for k in ("truth", "qs", "per_q", "summary"))
    steps = truth.shape[1] - 1
    rate = dict(zip(qs, summary["emerged"]["mean"], strict=True))
    true_blobs = float(np.mean([len(blob_table(f)[0]) for f in truth[:, 1:].reshape(-1, 40, 40)]))
    lo, hi = cfg.good_range
    good = [q for q in qs if lo <= q <= hi]
    top = max(qs)
    meets = bool(good) and top not in good and all(rate[top] > rate[q] for q in good)
    table = [
        {
            "q": q,
            "emerged blobs per step (mean)": summary["emerged"]["mean"][i],
            f"emerged within {cfg.near_px:g} px per step": summary["emerged_near"]["mean"][i],
            "spurious blobs per step (one-to-one)": summary["spurious"]["mean"][i],
            "emerged blobs in total": int(sum(len(c["events"]) for c in per_q[q])),
            "predicted / true blobs per image": f"{summary['blobs']['mean'][i]:.2f} / "
            f"{true_blobs:.2f}",
        }
        for i, q in enumerate(qs)
    ]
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
                f"every q in {lo}..{hi} measured",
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
        f"{steps} steps of the turn {cfg.turn} mm/s each, {len(per_q[qs[0]])} training run(s) "
        f"per q; scale {cfg.scale}. Definitions in the module docstring.",
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    cfg = Fig14Config.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


EXPERIMENT = register(
    Experiment(
        id=ID,
        paper="p1",
        title="P1 Fig. 14: obstacles emerging out of noise",
        run=run,
        stages=functools.partial(S.config_stages, Fig14Config),
    )
)
