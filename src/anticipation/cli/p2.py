"""Commands of the ``p2`` area: train the sector model, plan a goal, judge the centre (P2).

```
anticipation train sector --data DATASET --out MODEL_DIR [--epochs N] [--seed N]
anticipation plan goal SCENE.yaml --sector K --target PX --models MODEL_DIR
                       [--method anneal|powell|cem] [--speed-noise MM_S] [--max-links N]
                       [--seed N] [--json]
anticipation judge center SCENE.yaml --models MODEL_DIR [--seed N] [--json]
```

``plan goal`` and ``judge center`` take one observation of the scene (the robot at the scene's
pose, the simulated omnidirectional camera, P2's 10-sector sensing) and then only simulate
mentally: the planned commands are printed, not executed. ``MODEL_DIR`` is a sector model
directory written by ``train sector``, or a directory holding one in ``sector/``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.errors import ConfigError, DatasetError, ModelFileError

FRONT_SECTOR = 0
"""Index of the frontal sector in the SectorSensor's numbering."""
SECTOR_SUBDIR = "sector"
"""Sub-directory of a models directory that holds the sector model (``--models DIR``)."""


def sector_model_dir(path: str | Path) -> Path:
    """Resolve ``--models DIR`` to the sector model directory (``DIR`` or ``DIR/sector``)."""
    path = Path(path)
    if (path / "manifest.json").is_file():
        return path
    if (path / SECTOR_SUBDIR / "manifest.json").is_file():
        return path / SECTOR_SUBDIR
    raise ModelFileError(
        f"{path}: no sector model here (no manifest.json in it or in {SECTOR_SUBDIR}/); train "
        "one with 'anticipation train sector --data DATASET --out DIR'"
    )


def observe_sectors(scene_path: str | Path, seed: int) -> tuple[Any, np.ndarray]:
    """Load a scene and take one image at the robot's pose: ``(scene, sectors (10,) px)``.

    The image is P2's camera's (:func:`~anticipation.sensing.sectors.p2_camera`), the camera
    the sector models are trained with.
    """
    from anticipation.sensing.sectors import SectorSensor, p2_camera
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene

    scene = load_scene(scene_path)
    world = PioneerWorld(scene, camera=p2_camera(), seed=seed)
    sensor = SectorSensor(world.camera)
    return scene, np.asarray(sensor.process(world.observe()), dtype=np.float64)


def _fmt(values: Any) -> str:
    return " ".join(f"{v:6.1f}" for v in np.asarray(values).ravel())


def _train(args: argparse.Namespace) -> int:
    from anticipation.explore.dataset import load_dataset
    from anticipation.models.sector_mlp import SectorForwardModel

    if args.epochs < 1:
        raise ConfigError(f"--epochs must be an int >= 1; got {args.epochs}")
    from anticipation.experiments._p2_pipeline import seen_patterns

    data = load_dataset(args.data, kind="sectors")
    seen = seen_patterns(data)
    if not seen.any():
        raise DatasetError(
            f"{args.data}: every pattern has a frame with a blind sector (no obstacle seen); "
            "nothing to train on"
        )
    if not seen.all():
        print(f"left out {int((~seen).sum())} patterns with a blind sector (no obstacle seen)")
        data = data.subset(seen)
    model = SectorForwardModel(
        epochs=args.epochs, seed=args.seed, rprop_variant=args.rprop, progress=None
    )
    model.fit(data)
    model.save(args.out)
    print(
        f"trained sector model on {model.n_patterns_} patterns, {args.epochs} epochs; final "
        f"loss {model.loss_curve_[-1]:.4g} (normalised units); wrote {args.out}"
    )
    return 0


def _plan(args: argparse.Namespace) -> int:
    from anticipation.models.sector_mlp import SectorForwardModel
    from anticipation.simulate.goal import CrossEntropy, make_optimizer, plan_goal

    if not 0 <= args.sector <= 9:
        raise ConfigError(f"--sector must be an int in [0, 9]; got {args.sector}")
    if args.speed_noise is not None and args.method != "cem":
        raise ConfigError("--speed-noise applies to --method cem only")
    optimizer = (
        CrossEntropy(execution_noise_mm_s=args.speed_noise)
        if args.speed_noise is not None
        else make_optimizer(args.method)
    )
    from anticipation.experiments._p2_pipeline import too_close_px

    model = SectorForwardModel.load(sector_model_dir(args.models))
    scene, start = observe_sectors(args.scene, args.seed)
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


def _center(args: argparse.Namespace) -> int:
    from anticipation.models.sector_mlp import SectorForwardModel
    from anticipation.simulate.rotation import judge_center

    model = SectorForwardModel.load(sector_model_dir(args.models))
    scene, start = observe_sectors(args.scene, args.seed)
    j = judge_center(model, start, front_sector=FRONT_SECTOR)
    verdict = "center" if bool(j.is_center[0]) else "not_center"
    if args.json:
        print(
            json.dumps(
                {
                    "task": "center",
                    "scene": str(args.scene),
                    "verdict": verdict,
                    "variance_px2": float(j.variance[0]),
                    "frontal_px": j.frontal[0].tolist(),
                    "n_prediction_steps": int(j.frontal.shape[1] - 1),
                    "label": scene.label,
                }
            )
        )
        return 0
    print(
        f"{scene.name}: {verdict} (variance of the 11 frontal values {j.variance[0]:.2f} px², "
        "threshold 1 px²)"
    )
    print(f"frontal sector, right turns .. observation .. left turns: {_fmt(j.frontal[0])}")
    return 0


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add this area's commands to the top-level, ``train`` and ``judge`` sub-parsers."""
    p = train.add_parser("sector", help="train P2's 12-15-10 sector forward model (RPROP)")
    p.add_argument("--data", required=True, type=Path, help="a p2-train sector dataset (HDF5)")
    p.add_argument("--out", required=True, type=Path, help="model directory to write")
    p.add_argument("--epochs", type=int, default=3000, help="RPROP epochs (P2: 3000)")
    p.add_argument("--seed", type=int, default=0, help="weight initialisation seed")
    p.add_argument(
        "--rprop",
        choices=("rprop+", "irprop-"),
        default="rprop+",
        help="RPROP variant (default rprop+, Riedmiller & Braun 1993)",
    )
    p.set_defaults(handler=_train)

    plan = commands.add_parser("plan", help="plan actions by mental simulation")
    plan_kinds = plan.add_subparsers(dest="task", metavar="TASK", required=True)
    g = plan_kinds.add_parser(
        "goal", help="find wheel speeds that bring one sector to a value (P2 §2.6)"
    )
    g.add_argument("scene", type=Path, help="scene YAML (the robot's pose is the start)")
    g.add_argument("--sector", type=int, required=True, help="goal sector 0..9 (0 = front)")
    g.add_argument("--target", type=float, required=True, help="goal distance in px")
    g.add_argument("--models", type=Path, required=True, help="sector model directory")
    g.add_argument("--method", choices=("anneal", "powell", "cem"), default="anneal")
    g.add_argument(
        "--speed-noise",
        type=float,
        default=None,
        metavar="MM_S",
        help="cem only: plan against this wheel-speed error σ (mm/s; P2 Table 1 uses the one "
        "measured in the exploration data, about 2.6); default: the nominal cost",
    )
    g.add_argument("--max-links", type=int, default=8, help="longest chain tried (default 8)")
    g.add_argument("--seed", type=int, default=0, help="camera noise and optimiser seed")
    g.add_argument("--json", action="store_true", help="print one JSON object")
    g.set_defaults(handler=_plan)

    c = judge.add_parser("center", help="is the robot in the circle's centre? (P2 §2.7)")
    c.add_argument("scene", type=Path, help="scene YAML")
    c.add_argument("--models", type=Path, required=True, help="sector model directory")
    c.add_argument("--seed", type=int, default=0, help="camera noise seed")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(handler=_center)
