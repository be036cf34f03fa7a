"""``anticipation drive``: the robot drives a scene by mental simulation in a closed loop.

::

    anticipation drive SCENE.yaml --models DIR --task pass --replan-every 3 --out RUN
    anticipation drive circle.yaml --models SECTOR_DIR --task goal --sector 3 --target 55 --out RUN
    anticipation drive train-1.yaml --task explore --max-steps 60 --out RUN

``pass`` (P1 §4.2, §5): ``DIR`` holds ``forward/`` and optionally ``denoiser/`` (as for
``judge``); ``--policy learned`` replaces the three-sector rules by the mapping learned from the
bumper contacts of ``--exploration`` (a p1 dataset ``.h5``, the ``tactile.npz`` that ``--task
explore`` writes, or the labelled examples of a tactile exploration among brick arrangements,
``act.tactile``, as ``act.pass`` learns from; ``act.learned``). ``goal`` (P2 §3.2): ``DIR`` is
a sector model (or holds ``sector/``). ``explore``: P1 §3.1's random exploration with the
bumpers recorded. ``--replan-every inf`` is the open loop. ``--out`` gets ``drive.gif`` (camera
view beside the mental simulation that chose each command), ``trajectory.png`` (top view) and
``summary.json``; see docs/drive.md. A model no better than "unchanged" in the scene
(``_model_check.py``: the forward model for ``pass``, the sector model for ``goal``) gives a
warning on stderr and in ``summary.json``'s ``"warnings"``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from anticipation.cli import _checks as C
from anticipation.errors import ConfigError, DatasetError

MAX_STEPS = 1000
"""The largest ``--max-steps`` (2-s commands)."""
MAX_K = 1000


def _replan(text: str) -> int | None:
    if text.strip().lower() in ("inf", "infinity", "none"):
        return None
    return C.int_in(1, MAX_K)(text)


_replan.__name__ = "K"


def _pass_planner(args: argparse.Namespace):
    from anticipation.act.planners import AvoidancePlanner
    from anticipation.cli.p1_judge import load_anticipator
    from anticipation.experiments.act import plan_horizon
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import AvoidancePlan, retina_sectors

    anticipator = load_anticipator(args.models)
    horizon = args.horizon or plan_horizon(args.policy, args.replan_every, args.max_steps)
    if args.prediction_noise is not None and anticipator.denoiser is not None:
        anticipator.prediction_noise = args.prediction_noise  # the denoiser stays unchanged
    if args.policy == "rules":
        return AvoidancePlanner(anticipator, AvoidancePlan(), retina_sectors(Retina()), horizon)
    if args.exploration is None:
        raise ConfigError(
            "--policy learned needs --exploration DATA: a p1 exploration dataset (.h5), the "
            "tactile.npz of `drive --task explore`, or labelled tactile examples (.npz)"
        )
    from anticipation.act.learned import LearnedAvoidancePlan
    from anticipation.experiments.act import (
        LEARNED_BRANCH_HOLD,
        LEARNED_FORWARD_BIAS,
        LEARNED_THRESHOLD,
        fit_classifier,
    )

    try:
        classifier = fit_classifier(str(args.exploration))
    except DatasetError as exc:  # not a p1 dataset (a tactile.npz's errors say so themselves)
        raise DatasetError(
            f"--exploration: {exc} (expected a p1 exploration dataset, .h5, or the tactile.npz "
            "of `drive --task explore`)"
        ) from exc
    plan = LearnedAvoidancePlan(
        classifier,
        LEARNED_THRESHOLD,
        LEARNED_FORWARD_BIAS,
        branch_hold=LEARNED_BRANCH_HOLD,
    )
    return AvoidancePlanner(anticipator, plan, plan.reader, horizon)


def _drive(args: argparse.Namespace) -> int:
    out = C.check_out(args.out, "dir", args.force)
    import numpy as np

    from anticipation._atomic import atomic_dir
    from anticipation.experiments.act import side_by_side, trajectory_figure
    from anticipation.experiments.p1 import save_gif
    from anticipation.experiments.p2 import pyplot
    from anticipation.world.scene import load_scene

    scene = load_scene(args.scene)  # torch threads: --threads (main applied it; default 1)
    if args.task in ("pass", "goal") and args.models is None:
        raise ConfigError(f"--task {args.task} needs --models DIR")
    noise = args.speed_noise
    warnings: list[str] = []
    if args.task == "pass":
        from anticipation.act.episodes import pass_episode
        from anticipation.cli._model_check import under_training_warning, warn
        from anticipation.sensing.retina import Retina

        planner = _pass_planner(args)
        where = str(Path(args.models) / "forward")
        warning = under_training_warning(
            scene, Retina(), planner.anticipator.forward, args.seed, where
        )
        warnings = warn([warning] if warning else [])
        summary, ep, _ = pass_episode(
            scene,
            planner,
            replan_every=args.replan_every,
            max_steps=args.max_steps,
            seed=args.seed,
            speed_noise_mm_s=noise,
            record=True,
        )
        frames = side_by_side(ep.frames, center=Retina().robot_center)
        if args.policy == "learned":
            clf = planner.plan.classifier
            summary["classifier"] = {
                "exploration": str(args.exploration),
                "examples": clf.n_examples_,
                "contacts": clf.n_contacts_,
            }
    elif args.task == "goal":
        if args.sector is None or args.target is None:
            raise ConfigError("--task goal needs --sector K and --target PX")
        from anticipation.act.episodes import goal_episode
        from anticipation.act.planners import GoalPlanner
        from anticipation.cli.p2 import check_sector_model, sector_model_dir
        from anticipation.experiments.p2 import too_close_px
        from anticipation.models.sector_mlp import SectorForwardModel
        from anticipation.simulate.goal import make_optimizer

        model_dir = sector_model_dir(args.models)
        model = SectorForwardModel.load(model_dir)
        warnings = check_sector_model(scene, model, args.seed, model_dir, "drive")
        planner = GoalPlanner(
            model,
            make_optimizer(args.method),
            args.sector,
            args.target,
            max_links=args.max_links,
            min_distance_px=too_close_px(),
            seed=args.seed,
        )
        summary, ep, _ = goal_episode(
            scene,
            planner,
            scene.robot,
            replan_every=args.replan_every,
            max_steps=args.max_steps,
            seed=args.seed,
            speed_noise_mm_s=noise,
            record=True,
        )
        frames = side_by_side(ep.frames, goal=(args.sector, args.target))
    else:
        from anticipation.act.loop import explore
        from anticipation.act.robot import SimulatedRobot
        from anticipation.sensing.retina import Retina
        from anticipation.world.pioneer import PioneerWorld

        world = PioneerWorld(scene, seed=args.seed, speed_noise_mm_s=noise)
        robot, retina = SimulatedRobot(world), Retina(world.camera)
        data = explore(
            robot,
            retina.process,
            np.random.default_rng(args.seed),
            args.max_steps,
            keep_camera=True,
        )
        frames = side_by_side(
            [(c, im, None) for c, im in zip(data.pop("camera"), data["images"], strict=True)],
            center=retina.robot_center,
        )
        summary = {
            "outcome": "explored",
            "steps": len(data["commands"]),
            "bumps": int(data["bumped"].sum()),
            "commands": data["commands"].tolist(),
            "bumped": data["bumped"].tolist(),
            "path": [list(p) for p in robot.truth.poses],
            "collisions": len(robot.truth.contacts),
            "contacts": robot.truth.contacts,
        }
    summary.update(
        warnings=warnings,
        task=args.task,
        scene=str(args.scene),
        replan_every=args.replan_every,
        policy=args.policy if args.task == "pass" else None,
        seed=args.seed,
    )
    with atomic_dir(out) as tmp:
        save_gif(tmp / "drive.gif", frames, 0.5)
        fig = trajectory_figure([scene], [summary], [f"{scene.name}: {summary['outcome']}"])
        fig.savefig(tmp / "trajectory.png", dpi=110)
        pyplot().close(fig)
        if args.task == "explore":
            np.savez_compressed(tmp / "tactile.npz", **data)
        (tmp / "summary.json").write_text(json.dumps(summary, indent=1, default=float), "utf-8")
    brief = {
        k: summary.get(k) for k in ("task", "outcome", "steps", "collisions", "success", "error_px")
    }
    if warnings:
        brief["warnings"] = warnings
    print(json.dumps(brief) if args.json else f"{args.scene}: {brief} -> {out}")
    return 0


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add ``drive``."""
    text = "drive a scene by mental simulation in a closed loop (P1 §5, P2 §3.2; issue 16)"
    p = commands.add_parser("drive", help=text, description=text)
    p.add_argument("scene", type=Path, metavar="SCENE.yaml", help="scene file")
    p.add_argument(
        "--models",
        type=Path,
        default=None,
        metavar="DIR",
        help="pass: forward/ [+ denoiser/]; goal: a sector model (not for explore)",
    )
    p.add_argument(
        "--task",
        choices=("pass", "goal", "explore"),
        required=True,
        help="pass a passage or stop at a dead end (P1), reach a goal (P2), explore",
    )
    p.add_argument(
        "--replan-every",
        type=_replan,
        default=3,
        metavar="K",
        help=f"commands executed per cycle, 1..{MAX_K}, or 'inf' (open loop); "
        "default 3 (goal: use 1)",
    )
    p.add_argument(
        "--max-steps",
        type=C.int_in(1, MAX_STEPS),
        default=40,
        metavar="N",
        help=f"2-s commands executed at most, 1..{MAX_STEPS} (default 40)",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="output directory: drive.gif, trajectory.png, summary.json",
    )
    C.add_force(p)
    C.add_seed(p, "seed of the world's wheel and camera noise and of the planners")
    C.add_device(p)
    p.add_argument(
        "--policy",
        choices=("rules", "learned"),
        default="rules",
        help="pass: P1's three-sector rules (default) or the learned policy",
    )
    p.add_argument(
        "--exploration",
        type=Path,
        default=None,
        metavar="DATA",
        help="pass --policy learned: the exploration whose contacts it learns: a p1 dataset "
        "(.h5), the tactile.npz of --task explore, or labelled examples (.npz with images, "
        "commands, labels: act.tactile.save_examples, e.g. act.pass's act-tactile stage)",
    )
    p.add_argument(
        "--horizon",
        type=C.int_in(1, 1000),
        default=None,
        help="pass: prediction steps per cycle at most, 1..1000 (default: act.pass's, 12 for "
        "the rules and for --policy learned; open loop: the whole drive, at least "
        "--max-steps)",
    )
    p.add_argument(
        "--prediction-noise",
        type=C.float_in(0.0, 1.0),
        default=None,
        metavar="S2",
        help="pass: the denoiser's s² (default: the one stored with it), 0..1",
    )
    p.add_argument(
        "--speed-noise",
        type=C.float_in(0.0, 100.0),
        default=6.0,
        metavar="MM_S",
        help="the world's wheel-speed noise bound, 0..100 mm/s (default 6, P1 §5)",
    )
    p.add_argument("--sector", type=C.int_in(0, 9), default=None, help="goal: sector 0..9")
    p.add_argument(
        "--target",
        type=C.float_in(0.0, 200.0),
        default=None,
        metavar="PX",
        help="goal: the sector's target value, 0..200 px",
    )
    p.add_argument(
        "--method",
        choices=("anneal", "powell", "cem"),
        default="powell",
        help="goal: optimiser (default powell, P2 §2.6)",
    )
    p.add_argument(
        "--max-links",
        type=C.int_in(1, 20),
        default=6,
        help="goal: longest chain per plan, 1..20 (default 6)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON line")
    p.set_defaults(handler=_drive)
