"""act.pass's drives: the shipped set-ups, P1 §5's learned classifier, one task per run.

:func:`drive_setups` is an executor task: one training run's drives of every set-up under each
policy (the rules re-planning every K commands, the same plan open loop, the learned policy).
"""

from __future__ import annotations

from typing import Any

from anticipation.experiments.p1 import _judgments as J

LEARNED_THRESHOLD = 0.3
"""Contact risk at which the learned policy's least risky candidate counts as a dead end.

Chosen on the validation set-ups (docs/results/act.md, "branches"), with the turn branches,
jointly with :data:`LEARNED_BRANCH_HOLD`: over three validation sets (36 passages and 36 dead
ends per training run, the four quick runs) 0.25, 0.3 and their holds were the only settings
without a collision, and 0.3 drove the most passages of them (125 of 144 with a hold of 3);
0.35-0.6 drove 128-130 with 4-10 collisions. Every setting stopped at every dead end. Before
the branches it was 0.5 (0.5 and 0.7 drove as many validation passages then)."""
LEARNED_FORWARD_BIAS = 0.1
"""How much safer than going straight a turn must be for the learned policy to take it (risk).

Chosen on the validation set-ups (docs/results/act.md): 0.05 stopped in front of a validation
corridor that 0.1 and 0.15 drove through; 0.1 and 0.15 drove as many passages."""
RULES_HORIZON = 12
"""Prediction steps per re-planning cycle for P1's rules (``act.pass``, ``drive --task pass``).

Chosen on the validation set-ups (``world.validation.validation_deadends``, seed 7101, 4 per
kind; docs/results/act.md, "the horizon"): every horizon from 8 to 40 drove all validation
passages and stopped at all dead ends without a contact with both quick models and the six
paper transport runs, while 5 let one paper run bump into a sparse dead end; 12 keeps a 50 %
margin above the shortest that never failed, and a cycle over it stays within issue 16's 50 ms
(``benchmarks/bench_drive.py``). Before 2026-12-18 it was 40."""
LEARNED_HORIZON = 12
"""Prediction steps per cycle for the learned policy, the rules' 12 (:data:`RULES_HORIZON`).

With the tactile exploration among brick arrangements and the forward-biased choice, 12 and 40
drove the same validation set-ups in all four quick training runs (docs/results/act.md, "the
learned policy"), and 12 keeps a cycle within issue 16's 50 ms. Before 2026-12-18 it was 40:
the classifier learned from P1's dataset traded its false stops for collisions at shorter
horizons."""
LEARNED_BRANCH_HOLD = 3
"""Steps the learned policy's two turn branches hold their turn (``LearnedAvoidancePlan``).

Chosen on the validation set-ups with :data:`LEARNED_THRESHOLD` (docs/results/act.md,
"branches"): at threshold 0.3, holds 3, 6 and 9 drove 125, 124 and 111 of the 144 validation
passage drives, no collision; at 0.5, holds 3 and 6 drove 128 and 129 with 9 collisions (the
greedy plan alone 103, 9 collisions). Every setting stopped at every dead end."""
POLICIES = ("rules", "open_loop", "learned")
"""The policies driven: P1's rules (re-planning), the same open loop, the learned policy."""


def shipped_setups(numbers: tuple[int, ...] | None = None) -> list[Any]:
    """The set-ups of P1 Fig. 11 in the paper's order (all 16, or the given 1-based numbers)."""
    from anticipation.world.scene import load_scene, shipped_scene_paths

    paths = sorted(shipped_scene_paths("p1-deadend"), key=lambda p: J._natural_key(p.stem))
    keep = range(1, len(paths) + 1) if numbers is None else numbers
    return [load_scene(paths[k - 1]) for k in keep]


def plan_horizon(policy: str, replan_every: int | None, max_steps: int) -> int:
    """The prediction steps a plan of ``policy`` simulates per cycle.

    Open loop (``replan_every`` ``None``) executes one plan for the whole drive, so that plan
    covers every command of it (at least ``max_steps``); with re-planning, the policy's own
    horizon (:data:`RULES_HORIZON` for ``"rules"``, :data:`LEARNED_HORIZON` for ``"learned"``).
    """
    own = LEARNED_HORIZON if policy == "learned" else RULES_HORIZON
    return open_loop_horizon(own, max_steps) if replan_every is None else own


def open_loop_horizon(horizon: int, max_steps: int) -> int:
    """The open loop's one plan: at least ``horizon`` steps and every command of the drive."""
    return max(horizon, max_steps)


def setup_name(scene: Any) -> str:
    """A shipped set-up's name without the scene set's prefix (``11-sparse-corridor``)."""
    return scene.name.split("p1-deadend-", 1)[-1]


def fit_classifier(dataset_path: str, epochs: int = 200, seed: int = 0) -> Any:
    """P1 §5's learned contact classifier from an exploration (``act.learned``).

    ``dataset_path``: a P1 exploration dataset (``.h5``, its recorded bumper contacts), a
    ``drive --task explore`` recording (``tactile.npz``: images, commands, bumpers) or the
    labelled examples of a tactile exploration (``act.tactile.save_examples``: images,
    commands, labels; act.pass's ``act-tactile`` stage).
    """
    from pathlib import Path

    from anticipation.act import learned as L

    if Path(dataset_path).suffix.lower() == ".npz":
        from anticipation.act import tactile

        if "labels" in _npz_keys(dataset_path):
            examples = tactile.load_examples(dataset_path)
        else:
            examples = L.recording_examples(**L.load_recording(dataset_path))
    else:
        from anticipation.explore.dataset import load_dataset

        examples = L.tactile_examples(load_dataset(dataset_path, kind="retina"))
    return L.ContactClassifier(epochs=epochs, seed=seed).fit(*examples)


def _npz_keys(path: str) -> list[str]:
    """The array names of an ``.npz`` (none when it cannot be read: the loader then says why)."""
    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as data:
            return list(data.files)
    except (OSError, ValueError):
        return []


def drive_setups(job: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """One training run's drives of every set-up under each policy (an executor task).

    Args:
        job: ``run`` (a ``TrainingRun``), ``scenes``, ``seeds`` (world seed per scene),
            ``classifier`` (or ``None``: no learned policy), ``horizon`` (the rules'),
            ``learned_horizon``, ``max_steps``, ``replan_every``, ``policies``. The open loop's
            one plan covers the whole drive: ``max(horizon, max_steps)`` steps.
    """
    from anticipation.act.episodes import pass_episode
    from anticipation.act.learned import LearnedAvoidancePlan
    from anticipation.act.planners import AvoidancePlanner
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import AvoidancePlan, retina_sectors

    anticipator = J.load_run(job["run"])
    sectors = retina_sectors(Retina())
    rules = AvoidancePlanner(anticipator, AvoidancePlan(), sectors, job["horizon"])
    whole = open_loop_horizon(job["horizon"], job["max_steps"])
    open_loop = AvoidancePlanner(anticipator, AvoidancePlan(), sectors, whole)
    planners = {"rules": (rules, job["replan_every"]), "open_loop": (open_loop, None)}
    if job.get("classifier") is not None:
        plan = LearnedAvoidancePlan(
            job["classifier"],
            threshold=job["threshold"],
            forward_bias=job.get("forward_bias", LEARNED_FORWARD_BIAS),
            branch_hold=job.get("branch_hold", LEARNED_BRANCH_HOLD),
        )
        learned = AvoidancePlanner(anticipator, plan, plan.reader, job["learned_horizon"])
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


def recorded_drive(
    run: Any, scene: Any, horizon: int, replan_every: int, max_steps: int, seed: int
) -> tuple[Any, tuple[float, float]]:
    """One drive of ``scene`` by P1's rules with every frame recorded (for the report's GIF).

    Returns the episode (``act.episodes.pass_episode``'s) and the retina's robot centre.
    """
    from anticipation.act.episodes import pass_episode
    from anticipation.act.planners import AvoidancePlanner
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import AvoidancePlan, retina_sectors

    retina = Retina()
    planner = AvoidancePlanner(J.load_run(run), AvoidancePlan(), retina_sectors(retina), horizon)
    _, ep, _ = pass_episode(
        scene, planner, replan_every=replan_every, max_steps=max_steps, seed=seed, record=True
    )
    return ep, retina.robot_center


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
