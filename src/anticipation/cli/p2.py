"""Commands of the ``p2`` area: train the sector model, plan a goal, judge the centre (P2).

```
anticipation train sector --data DATASET --out MODEL_DIR [--scale tiny|quick|paper] [--epochs N]
                          [--seed N] [--force]
anticipation plan goal SCENE.yaml --sector K --target PX --models MODEL_DIR
                       [--method anneal|powell|cem] [--speed-noise MM_S] [--max-links N]
                       [--seed N] [--json]
anticipation judge center SCENE.yaml --models MODEL_DIR [--seed N] [--json]
```

``plan goal`` (its parser and handler in ``p2_plan.py``) and ``judge center`` take one
observation of the scene (the robot at the scene's pose, the simulated omnidirectional camera,
P2's 10-sector sensing) and then only simulate mentally: the planned commands are printed, not
executed. ``MODEL_DIR`` is a sector model directory written by ``train sector``, or a directory
holding one in ``sector/``. A sector model that predicts the scene's next sectors no better than
"sectors unchanged" (``_model_check.py``) gives a warning on stderr and in ``"warnings"``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.cli import _checks as C
from anticipation.cli import _recipes as R
from anticipation.errors import DatasetError, ModelFileError
from anticipation.scales import SCALES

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


def check_sector_model(scene: Any, model: Any, seed: int, where: Path, used: str) -> list[str]:
    """Warn (stderr) when the sector model is no better than "sectors unchanged" in ``scene``.

    Returns the warnings (for ``"warnings"`` in JSON); see ``_model_check.py``.
    """
    from anticipation.cli._model_check import sector_warning, warn

    warning = sector_warning(scene, model, seed, str(where), used)
    return warn([warning] if warning else [])


def observe_sectors(scene_path: str | Path, seed: int) -> tuple[Any, np.ndarray]:
    """Load a scene and take one image at the robot's pose: ``(scene, sectors (10,) px)``.

    The image is P2's camera's (:func:`~anticipation.world.omnicam.p2_camera`), the camera
    the sector models are trained with.
    """
    from anticipation.sensing.sectors import SectorSensor
    from anticipation.world.omnicam import p2_camera
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene

    scene = load_scene(scene_path)
    world = PioneerWorld(scene, camera=p2_camera(), seed=seed)
    sensor = SectorSensor(world.camera)
    return scene, np.asarray(sensor.process(world.observe()), dtype=np.float64)


def _fmt(values: Any) -> str:
    return " ".join(f"{v:6.1f}" for v in np.asarray(values).ravel())


def _train(args: argparse.Namespace) -> int:
    from anticipation.explore.dataset import load_training_dataset
    from anticipation.models.io import record_training_data, training_data
    from anticipation.models.sector_mlp import SectorForwardModel

    C.check_epochs(args.epochs)
    out = C.check_out(args.out, "dir", args.force)
    from anticipation.experiments.p2 import seen_patterns

    epochs = args.epochs if args.epochs is not None else R.sector_epochs(args.scale)

    data = load_training_dataset(args.data, kind="sectors")
    source = training_data(args.data, content_hash=data.content_hash)
    seen = seen_patterns(data)
    if not seen.any():
        raise DatasetError(
            f"{args.data}: every pattern has a frame with a blind sector (no obstacle seen); "
            "nothing to train on"
        )
    if not seen.all():
        print(f"left out {int((~seen).sum())} patterns with a blind sector (no obstacle seen)")
        data = data.subset(seen)
    seconds, reference = R.epoch_estimate("sector", epochs, int(seen.sum()))
    R.say_estimate(
        f"train sector --scale {args.scale}: {epochs} epochs on {int(seen.sum())} patterns",
        seconds,
        reference,
    )
    model = SectorForwardModel(
        epochs=epochs, seed=args.seed, rprop_variant=args.rprop, progress=None
    )
    model.fit(data)
    model.save(out)
    record_training_data(out, source)
    print(
        f"trained sector model on {model.n_patterns_} patterns, {epochs} epochs; final "
        f"loss {model.loss_curve_[-1]:.4g} (normalised units); wrote {out}"
    )
    return 0


def _center(args: argparse.Namespace) -> int:
    from anticipation.models.sector_mlp import SectorForwardModel
    from anticipation.simulate.rotation import judge_center

    model_dir = sector_model_dir(args.models)
    model = SectorForwardModel.load(model_dir)
    scene, start = observe_sectors(args.scene, args.seed)
    warnings = check_sector_model(scene, model, args.seed, model_dir, "verdict")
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
                    "warnings": warnings,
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
    p.add_argument("--scale", choices=SCALES, default="quick", help=R.SCALE_HELP)
    p.add_argument(
        "--epochs",
        type=int,
        default=None,
        help=f"RPROP epochs, 1..{C.MAX_EPOCHS} (default: the recipe's; quick and paper 3000 "
        "as in P2, tiny 100)",
    )
    C.add_seed(p, "weight initialisation seed")
    C.add_device(p)
    C.add_force(p)
    p.add_argument(
        "--rprop",
        choices=("rprop+", "irprop-"),
        default="rprop+",
        help="RPROP variant (default rprop+, Riedmiller & Braun 1993)",
    )
    p.set_defaults(handler=_train)

    c = judge.add_parser("center", help="is the robot in the circle's centre? (P2 §2.7)")
    c.add_argument("scene", type=Path, help="scene YAML")
    c.add_argument("--models", type=Path, required=True, help="sector model directory")
    C.add_seed(c, "camera noise seed")
    C.add_device(c)
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(handler=_center)
