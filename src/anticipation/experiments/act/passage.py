"""act.pass: the robot drives the 16 dead-end/passage set-ups by mental simulation (issue 16).

Each set-up of P1 Fig. 11 (``world/scenes/p1-deadend``) is driven in the simulated world, with
its wheel noise (±6 mm/s, P1 §5), by the receding-horizon loop of ``act.loop``: take a camera
image, simulate P1's avoidance rules (§4.2) on the learned anticipator, execute the first K
commands, re-plan. A passage is passed when the robot gets out the far side without a contact;
a dead end is recognised when it stops on a "dead end" verdict without a contact (P1 §5's
closed loop; ``act.episodes``). Beside it, for the same set-ups and world seeds: the same plan
executed open loop (K = ∞, one plan from the first image) and P1 §5's learned policy
(``act.learned``: the contact risk of three candidate commands, learned from the bumper
contacts of the exploration data, replaces the three-sector rules).

Choices made on the validation set-ups (``world.validation.validation_deadends``, seed 7101,
2 per kind), quick models, 2026-12 (see docs/drive.md): K = 3 (K = 1 and 3 drove all 8
passages and stopped at all 8 dead ends with both forward models and both denoisers; K = 5
lost 2 passages with P1's Eq. 1, open loop 3); horizon 40 prediction steps per cycle.

Targets (issue 16), per training run: the passages all driven through and the dead ends all
recognised, 0 collisions (the issue's "≥ 15 of 16" on 8 + 8 set-ups: 8 of 8 each).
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

ID = "act.pass"
REPLAN_EVERY = 3
"""K, chosen on the validation set-ups (module docstring)."""
SIZES = {
    "tiny": {"setups": (1, 3), "horizon": 4, "max_steps": 3, "learned_epochs": 30},
    "quick": {"setups": None, "horizon": 40, "max_steps": 40, "learned_epochs": 200},
    "paper": {"setups": None, "horizon": 40, "max_steps": 40, "learned_epochs": 200},
}
LEARNED_THRESHOLD = 0.5
"""Contact risk below which a candidate command counts as safe (the learned policy)."""
POLICIES = ("rules", "open_loop", "learned")


def shipped_setups(numbers: tuple[int, ...] | None = None) -> list[Any]:
    """The set-ups of P1 Fig. 11 in the paper's order (all 16, or the given 1-based numbers)."""
    from anticipation.world.scene import load_scene, shipped_scene_paths

    paths = sorted(shipped_scene_paths("p1-deadend"), key=lambda p: J._natural_key(p.stem))
    keep = range(1, len(paths) + 1) if numbers is None else numbers
    return [load_scene(paths[k - 1]) for k in keep]


def fit_classifier(dataset_path: str, epochs: int = 200, seed: int = 0) -> Any:
    """P1 §5's learned contact classifier from an exploration dataset (``act.learned``)."""
    from anticipation.act.learned import ContactClassifier, tactile_examples
    from anticipation.explore.dataset import load_dataset

    data = load_dataset(dataset_path, kind="retina")
    return ContactClassifier(epochs=epochs, seed=seed).fit(*tactile_examples(data))


def drive_setups(job: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """One training run's drives of every set-up under each policy (an executor task).

    Args:
        job: ``run`` (a ``TrainingRun``), ``scenes``, ``seeds`` (world seed per scene),
            ``classifier`` (or ``None``: no learned policy), ``horizon``, ``max_steps``,
            ``replan_every``, ``policies``.
    """
    from anticipation.act.episodes import pass_episode
    from anticipation.act.learned import LearnedAvoidancePlan
    from anticipation.act.planners import AvoidancePlanner
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import AvoidancePlan, retina_sectors

    anticipator = J.load_run(job["run"])
    rules = AvoidancePlanner(anticipator, AvoidancePlan(), retina_sectors(Retina()), job["horizon"])
    planners = {"rules": (rules, job["replan_every"]), "open_loop": (rules, None)}
    if job.get("classifier") is not None:
        plan = LearnedAvoidancePlan(job["classifier"], threshold=job["threshold"])
        learned = AvoidancePlanner(anticipator, plan, plan.reader, job["horizon"])
        planners["learned"] = (learned, job["replan_every"])
    out: dict[str, list[dict[str, Any]]] = {}
    for name in job["policies"]:
        if name not in planners:
            continue
        planner, k = planners[name]
        out[name] = []
        for scene, seed in zip(job["scenes"], job["seeds"], strict=True):
            summary, _, _ = pass_episode(
                scene, planner, replan_every=k, max_steps=job["max_steps"], seed=seed
            )
            out[name].append(summary)
    return out


def tally(summaries: list[dict[str, Any]]) -> dict[str, int]:
    """Passages driven through, dead ends recognised, and collisions, of one policy's drives."""
    passages = [s for s in summaries if s["label"] == "passage"]
    dead = [s for s in summaries if s["label"] == "dead_end"]
    return {
        "passages": len(passages),
        "passed": sum(s["success"] for s in passages),
        "dead_ends": len(dead),
        "recognised": sum(s["success"] for s in dead),
        "collisions": sum(s["collisions"] for s in summaries),
    }


def run(ctx: RunContext) -> ExperimentResult:
    """Run the experiment (see the module docstring)."""
    from anticipation.experiments.act import _outputs as _act_outputs
    from anticipation.experiments.p1 import _pipeline as pipe

    size = SIZES[ctx.scale]
    scenes = shipped_setups(size["setups"])
    runs = J.training_runs(ctx)
    clf = fit_classifier(str(pipe.p1_dataset(ctx)), size["learned_epochs"], ctx.seed_for(ID))
    seeds = [ctx.seed_for(ID, s.name) for s in scenes]
    jobs = [
        {
            "run": r,
            "scenes": scenes,
            "seeds": seeds,
            "classifier": clf,
            "threshold": LEARNED_THRESHOLD,
            "horizon": size["horizon"],
            "max_steps": size["max_steps"],
            "replan_every": REPLAN_EVERY,
            "policies": POLICIES,
        }
        for r in runs
    ]
    outs = ctx.map(drive_setups, jobs, desc=f"{ID} drives")
    tallies = {r.label: {p: tally(o[p]) for p in o} for r, o in zip(runs, outs, strict=True)}
    targets = _targets(tallies, len(runs), runs)
    table = []
    for r, o in zip(runs, outs, strict=True):
        for k, scene in enumerate(scenes):
            row = {"run": r.label, "setup": scene.name.rsplit("-", 2)[-2], "label": scene.label}
            for p in o:
                s = o[p][k]
                row[p] = f"{'ok' if s['success'] else 'FAIL'} ({s['outcome']}, {s['steps']} steps)"
            table.append(row)
    summary_rows = [
        {"run": label, "policy": p, **t} for label, per in tallies.items() for p, t in per.items()
    ]
    figures = _figures(ctx, _act_outputs, scenes, runs[0], outs[0])
    return ExperimentResult(
        id=ID,
        title="act.pass: driving the 16 set-ups by mental simulation (closed loop, issue 16)",
        values={
            "replan_every": REPLAN_EVERY,
            "horizon": size["horizon"],
            "tallies": tallies,
            "classifier": {"examples": clf.n_examples_, "contacts": clf.n_contacts_},
            "plan_s_mean": {
                r.label: float(np.mean([s["plan_s_mean"] for s in o["rules"]]))
                for r, o in zip(runs, outs, strict=True)
            },
        },
        targets=targets,
        figures=figures,
        tables={"drives per policy and training run": summary_rows, "drives per set-up": table},
        notes=(
            f"K = {REPLAN_EVERY} commands per cycle; open loop = one plan from the first image, "
            "then forward blind. The open-loop and learned-policy rows are reported, not "
            f"targets. Scale {ctx.scale}: {len(scenes)} set-up(s), {len(runs)} training run(s)."
        ),
    )


def _targets(tallies: dict, n_runs: int, runs: list) -> list[Target]:
    rules = [t["rules"] for t in tallies.values()]
    caveat = "the 16 set-ups hold 8 passages and 8 dead ends: '15 of 16' is read as 8 of 8 each"
    return [
        Target(
            f"passages of the 16 set-ups, pass with re-planning every K = {REPLAN_EVERY} (<= 5) "
            "steps: >= 15 of 16 driven through, 0 collisions",
            [{"passed": t["passed"], "of": t["passages"]} for t in rules],
            all(t["passed"] == t["passages"] for t in rules) and _clean(tallies, "rules"),
            caveat=f"{caveat}; every training run ({n_runs}). " + J.runs_caveat(runs),
        ),
        Target(
            "dead ends, pass: >= 15 of 16 recognised and stopped in front, 0 collisions",
            [{"recognised": t["recognised"], "of": t["dead_ends"]} for t in rules],
            all(t["recognised"] == t["dead_ends"] for t in rules) and _clean(tallies, "rules"),
            caveat=f"{caveat}; every training run ({n_runs}).",
        ),
    ]


def _clean(tallies: dict, policy: str) -> bool:
    return all(t[policy]["collisions"] == 0 for t in tallies.values())


def _figures(ctx: RunContext, draw: Any, scenes: list, tr: Any, out: dict) -> list[Figure]:
    from anticipation.act.episodes import pass_episode
    from anticipation.act.planners import AvoidancePlanner
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import AvoidancePlan, retina_sectors

    rel_png = ctx.save_figure(
        draw.trajectory_figure(
            scenes,
            out["rules"],
            [
                f"{s.name[12:]}: {'ok' if r['success'] else 'FAIL'}"
                for s, r in zip(scenes, out["rules"], strict=True)
            ],
        ),
        "act_pass_trajectories.png",
    )
    k = len(scenes) - 1
    size = SIZES[ctx.scale]
    retina = Retina()
    planner = AvoidancePlanner(
        J.load_run(tr), AvoidancePlan(), retina_sectors(retina), size["horizon"]
    )
    _, ep, _ = pass_episode(
        scenes[k],
        planner,
        replan_every=REPLAN_EVERY,
        max_steps=size["max_steps"],
        seed=ctx.seed_for(ID, scenes[k].name),
        record=True,
    )
    gif, rel_gif = ctx.figure_path("act_pass_drive.gif")
    J.save_gif(gif, draw.side_by_side(ep.frames, center=retina.robot_center))
    return [
        Figure(
            rel_png,
            f"Top view of the closed-loop drives (rules, K = {REPLAN_EVERY}, run "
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
    Experiment(id=ID, paper="p1", title="act.pass: driving by mental simulation", run=run)
)
