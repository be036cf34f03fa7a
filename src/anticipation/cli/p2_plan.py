"""``anticipation plan goal``: wheel speeds that bring one sector to a value (P2 §2.6).

The command of the ``p2`` area that plans (see ``p2.py`` for the area's other commands): one
observation of the scene, then only mental simulation with the sector model; the planned
commands are printed, not executed. An under-trained sector model gives a warning
(``p2.check_sector_model``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from anticipation.cli import _checks as C
from anticipation.cli.p2 import _fmt, check_sector_model, observe_sectors, sector_model_dir
from anticipation.errors import ConfigError

MAX_TARGET_PX = 200.0
"""Largest ``plan goal --target`` (px): beyond any sector distance of P2's camera image."""


def _plan(args: argparse.Namespace) -> int:
    from anticipation.models.sector_mlp import SectorForwardModel
    from anticipation.simulate.goal import CrossEntropy, make_optimizer, plan_goal

    if args.speed_noise is not None and args.method != "cem":
        raise ConfigError("--speed-noise applies to --method cem only")
    optimizer = (
        CrossEntropy(execution_noise_mm_s=args.speed_noise)
        if args.speed_noise is not None
        else make_optimizer(args.method)
    )
    from anticipation.experiments.p2 import too_close_px

    model_dir = sector_model_dir(args.models)
    model = SectorForwardModel.load(model_dir)
    scene, start = observe_sectors(args.scene, args.seed)
    warnings = check_sector_model(scene, model, args.seed, model_dir, "plan")
    plan = plan_goal(
        model,
        start,
        args.sector,
        args.target,
        optimizer,
        seed=args.seed,
        max_links=args.max_links,
        min_distance_px=too_close_px(),
    )
    if args.json:
        print(
            json.dumps(
                {
                    "task": "plan-goal",
                    "scene": str(args.scene),
                    "method": args.method,
                    "sector": args.sector,
                    "target_px": args.target,
                    "found": plan.found,
                    "n_links": plan.n_links,
                    "commands_mm_s": plan.commands.tolist(),
                    "predicted_px": plan.predicted.tolist(),
                    "predicted_value_px": float(plan.predicted[-1, args.sector]),
                    "observed_value_px": float(start[args.sector]),
                    "n_evaluations": plan.n_evals,
                    "warnings": warnings,
                }
            )
        )
        return 0
    verdict = "found" if plan.found else "no sequence within 0.5 px found; best"
    print(
        f"{scene.name}: goal sector {args.sector} -> {args.target:g} px (now "
        f"{start[args.sector]:.1f} px), method {args.method}: {verdict} with {plan.n_links} "
        f"link(s), predicted {plan.predicted[-1, args.sector]:.2f} px"
    )
    print("link    v_L    v_R | predicted sectors 0..9 (px)")
    print(f"   0      -      - | {_fmt(plan.predicted[0])}")
    for t, (vl, vr) in enumerate(plan.commands, start=1):
        print(f"{t:4d} {vl:6.1f} {vr:6.1f} | {_fmt(plan.predicted[t])}")
    return 0


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add ``plan goal`` to the top-level commands."""
    plan = commands.add_parser("plan", help="plan actions by mental simulation")
    plan_kinds = plan.add_subparsers(dest="task", metavar="TASK", required=True)
    g = plan_kinds.add_parser(
        "goal", help="find wheel speeds that bring one sector to a value (P2 §2.6)"
    )
    g.add_argument("scene", type=Path, help="scene YAML (the robot's pose is the start)")
    g.add_argument(
        "--sector", type=C.int_in(0, 9), required=True, help="goal sector 0..9 (0 = front)"
    )
    g.add_argument(
        "--target",
        type=C.float_in(0.0, MAX_TARGET_PX),
        required=True,
        help=f"goal distance in px, 0..{MAX_TARGET_PX:g} (show --camera p2 draws the sectors)",
    )
    g.add_argument("--models", type=Path, required=True, help="sector model directory")
    g.add_argument(
        "--method",
        choices=("anneal", "powell", "cem"),
        default="anneal",
        help="simulated annealing (P2, default), Powell's method or the cross-entropy method",
    )
    g.add_argument(
        "--speed-noise",
        type=C.float_in(0.0, 100.0),
        default=None,
        metavar="MM_S",
        help="cem only: plan against this wheel-speed error σ (mm/s; P2 Table 1 uses the one "
        "measured in the exploration data, about 2.6); default: the nominal cost",
    )
    g.add_argument(
        "--max-links",
        type=C.int_in(1, 16),
        default=8,
        help="longest chain tried, 1..16 (default 8, P2)",
    )
    C.add_seed(g, "camera noise and optimiser seed")
    C.add_device(g)
    g.add_argument("--json", action="store_true", help="print one JSON object")
    g.set_defaults(handler=_plan)
