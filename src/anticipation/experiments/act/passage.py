"""act.pass: the robot drives the 16 dead-end/passage set-ups by mental simulation (issue 16).

Each set-up of P1 Fig. 11 (``world/scenes/p1-deadend``) is driven in the simulated world, with
its wheel noise (±6 mm/s, P1 §5), by the receding-horizon loop of ``act.loop``: take a camera
image, simulate P1's avoidance rules (§4.2) on the learned anticipator, execute the first K
commands, re-plan. A passage is passed when the robot gets out the far side without a contact;
a dead end is recognised when it stops on a "dead end" verdict without a contact (P1 §5's
closed loop; ``act.episodes``). Beside it, for the same set-ups and world seeds: the same plan
executed open loop (K = ∞, one plan from the first image) and P1 §5's learned policy
(``act.learned``: three candidates' contact risk, learned from the bumper contacts of a tactile
exploration among brick arrangements, ``_tactile``'s stage, replaces the three-sector rules).

Chosen on validation set-ups (``world.validation.validation_deadends``), never on the 16 test
set-ups (``docs/results/act.md``): K = 3; 12 prediction steps per cycle (``_drives``; the open
loop's one plan covers the whole drive); the learned policy's threshold, bias, branch hold.

Targets (issue 16), per training run: the passages all driven through and the dead ends all
recognised, 0 collisions (the issue's "≥ 15 of 16" on 8 + 8 set-ups: 8 of 8 each).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from anticipation.experiments.act._drives import (
    LEARNED_BRANCH_HOLD,
    LEARNED_FORWARD_BIAS,
    LEARNED_HORIZON,
    LEARNED_THRESHOLD,
    POLICIES,
    RULES_HORIZON,
    drive_setups,
    fit_classifier,
    recorded_drive,
    setup_name,
    shipped_setups,
    tally,
)
from anticipation.experiments.act._tactile import pass_stages, tactile_examples_path
from anticipation.experiments.base import (
    Experiment,
    ExperimentResult,
    Figure,
    RunContext,
    Target,
    register,
)
from anticipation.experiments.config import ExperimentConfig
from anticipation.experiments.p1 import _judgments as J

ID = "act.pass"
REPLAN_EVERY = 3
"""K, chosen on the validation set-ups (module docstring)."""


@dataclasses.dataclass(frozen=True)
class PassConfig(ExperimentConfig):
    """act.pass's sizes and protocol.

    Attributes:
        scale: the scale these sizes belong to.
        setups: 1-based numbers of the set-ups driven (``None``: all 16).
        horizon: prediction steps simulated per cycle by P1's rules (the open loop's one
            plan: ``max(horizon, max_steps)``, the whole drive).
        learned_horizon: prediction steps simulated per cycle by the learned policy.
        max_steps: commands executed at most per drive.
        learned_epochs: training epochs of the learned contact classifier.
        replan_every: K, commands executed per cycle before re-planning.
        learned_threshold: contact risk below which the learned policy counts a command safe.
        learned_branch_hold: ``LearnedAvoidancePlan.branch_hold`` (0: the greedy plan alone).
    """

    scale: str = "quick"
    setups: tuple[int, ...] | None = None
    horizon: int = RULES_HORIZON
    learned_horizon: int = LEARNED_HORIZON
    max_steps: int = 40
    learned_epochs: int = 200
    replan_every: int = REPLAN_EVERY
    learned_threshold: float = LEARNED_THRESHOLD
    learned_branch_hold: int = LEARNED_BRANCH_HOLD

    PER_SCALE: ClassVar[dict[str, dict[str, Any]]] = {
        "tiny": {
            "scale": "tiny",
            "setups": (1, 3),
            "horizon": 4,
            "learned_horizon": 4,
            "max_steps": 3,
            "learned_epochs": 30,
        },
        **{scale: {"scale": scale} for scale in ("quick", "paper")},  # the defaults above
    }


def measure(ctx: RunContext, cfg: PassConfig) -> dict[str, Any]:
    """Every training run's drives of the set-ups under each policy, and their tallies."""
    scenes = shipped_setups(cfg.setups)
    runs = J.training_runs(ctx)
    clf = fit_classifier(str(tactile_examples_path(ctx)), cfg.learned_epochs, ctx.seed_for(ID))
    seeds = [ctx.seed_for(ID, s.name) for s in scenes]
    jobs = [
        {
            "run": r,
            "scenes": scenes,
            "seeds": seeds,
            "classifier": clf,
            "threshold": cfg.learned_threshold,
            "forward_bias": LEARNED_FORWARD_BIAS,
            "branch_hold": cfg.learned_branch_hold,
            "horizon": cfg.horizon,
            "learned_horizon": cfg.learned_horizon,
            "max_steps": cfg.max_steps,
            "replan_every": cfg.replan_every,
            "policies": POLICIES,
        }
        for r in runs
    ]
    outs = ctx.map(drive_setups, jobs, desc=f"{ID} drives")
    tallies = {r.label: {p: tally(o[p]) for p in o} for r, o in zip(runs, outs, strict=True)}
    return {"scenes": scenes, "runs": runs, "classifier": clf, "outs": outs, "tallies": tallies}


def result(cfg: PassConfig, measured: dict[str, Any], figures: list[Figure]) -> ExperimentResult:
    """The two targets (every training run), the tables and the result."""
    scenes, runs, outs = measured["scenes"], measured["runs"], measured["outs"]
    tallies, clf = measured["tallies"], measured["classifier"]
    table = []
    for r, o in zip(runs, outs, strict=True):
        for k, scene in enumerate(scenes):
            row = {"run": r.label, "setup": setup_name(scene), "label": scene.label}
            for p in o:
                s = o[p][k]
                row[p] = f"{'ok' if s['success'] else 'FAIL'} ({s['outcome']}, {s['steps']} steps)"
            table.append(row)
    summary_rows = [
        {"run": label, "policy": p, **t} for label, per in tallies.items() for p, t in per.items()
    ]
    return ExperimentResult(
        id=ID,
        title="act.pass: driving the 16 set-ups by mental simulation (closed loop, issue 16)",
        values={
            "replan_every": cfg.replan_every,
            "horizon": cfg.horizon,
            "learned_horizon": cfg.learned_horizon,
            "learned_threshold": cfg.learned_threshold,
            "learned_branch_hold": cfg.learned_branch_hold,
            "tallies": tallies,
            "classifier": {
                "source": "tactile exploration among brick arrangements (act-tactile stage)",
                "examples": clf.n_examples_,
                "contacts": clf.n_contacts_,
            },
            "plan_s_mean": {
                r.label: float(np.mean([s["plan_s_mean"] for s in o["rules"]]))
                for r, o in zip(runs, outs, strict=True)
            },
        },
        targets=_targets(cfg, tallies, len(runs), runs),
        figures=figures,
        tables={"drives per policy and training run": summary_rows, "drives per set-up": table},
        notes=(
            f"K = {cfg.replan_every} commands per cycle; open loop = one plan from the first "
            "image, then forward blind. The open-loop and learned-policy rows are reported, not "
            f"targets. Scale {cfg.scale}: {len(scenes)} set-up(s), {len(runs)} training run(s)."
        ),
    )


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring): measure, draw, judge."""
    cfg = PassConfig.for_scale(ctx.scale)
    measured = measure(ctx, cfg)
    return result(cfg, measured, figures(ctx, cfg, measured))


def _targets(cfg: PassConfig, tallies: dict, n_runs: int, runs: list) -> list[Target]:
    rules = [t["rules"] for t in tallies.values()]
    n_pass, n_dead = rules[0]["passages"], rules[0]["dead_ends"]
    clean = all(t["collisions"] == 0 for t in rules)
    every = f"in every training run ({n_runs}):"
    tail = "0 collisions in any rules drive (issue 16: >= 15 of 16; 8 passages + 8 dead ends)"
    return [
        Target(
            f"passages, pass with re-planning every K = {cfg.replan_every} (<= 5) steps, "
            f"{every} all {n_pass} passages driven through, {tail}",
            [{"passed": t["passed"], "of": t["passages"]} for t in rules],
            all(t["passed"] == t["passages"] for t in rules) and clean,
            caveat=J.runs_caveat(runs),
        ),
        Target(
            f"dead ends, pass, {every} all {n_dead} dead ends recognised and stopped in front, "
            f"{tail}",
            [{"recognised": t["recognised"], "of": t["dead_ends"]} for t in rules],
            all(t["recognised"] == t["dead_ends"] for t in rules) and clean,
            caveat=J.runs_caveat(runs),
        ),
    ]


def figures(ctx: RunContext, cfg: PassConfig, measured: dict[str, Any]) -> list[Figure]:
    """The top view of the first run's drives, and a GIF of the last set-up's drive."""
    from anticipation.experiments.act import _outputs as draw

    scenes, tr, out = measured["scenes"], measured["runs"][0], measured["outs"][0]
    rel_png = ctx.save_figure(
        draw.trajectory_figure(
            scenes,
            out["rules"],
            [
                f"{setup_name(s)}: {'ok' if r['success'] else 'FAIL'}"
                for s, r in zip(scenes, out["rules"], strict=True)
            ],
        ),
        "act_pass_trajectories.png",
    )
    k = len(scenes) - 1
    ep, center = recorded_drive(
        tr,
        scenes[k],
        cfg.horizon,
        cfg.replan_every,
        cfg.max_steps,
        ctx.seed_for(ID, scenes[k].name),
    )
    gif, rel_gif = ctx.figure_path("act_pass_drive.gif")
    J.save_gif(gif, draw.side_by_side(ep.frames, center=center))
    return [
        Figure(
            rel_png,
            f"Top view of the closed-loop drives (rules, K = {cfg.replan_every}, run "
            f"{tr.label}): green the start footprint, blue the path and final footprint, red "
            "crosses contacts.",
        ),
        Figure(
            rel_gif,
            f"{scenes[k].name}: the true camera view (left) beside the mental image "
            "that chose each command (right; P1 Fig. 12's drawing), one frame per command.",
        ),
    ]


EXPERIMENT = register(
    Experiment(ID, "p1", "act.pass: driving by mental simulation", run, pass_stages)
)

__all__ = ["LEARNED_THRESHOLD", "PassConfig", "fit_classifier", "shipped_setups", "tally"]
