"""``anticipation judge distance|dead-end``: P1's perceptual judgments from one camera image.

The command renders the scene's camera image with ``PioneerWorld.observe`` (the robot standing
at the scene's pose), processes it with the ``Retina`` and simulates a movement plan on the
learned anticipator; the scene's ground truth (``label``, ``distance_m``) is never used by the
judgment and is printed beside it only for comparison::

    anticipation judge distance scene.yaml --models MODELS --json
    anticipation judge dead-end scene.yaml --models MODELS --plan search --max-depth 10

``MODELS`` holds ``forward/`` (a ``PixelForwardModel`` directory) and, optionally,
``denoiser/`` (a ``PatchDenoiser`` directory); without a denoiser the rollout is raw (P1 Fig. 7
shows why that fails after a few steps). ``--save-sequence FILE`` writes the mental image
sequence: ``.gif`` an animation, anything else ``.npz`` with ``images`` (T+1, 40, 40), ``sectors``
(T+1, 3) px and ``commands`` (T, 2) mm/s.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from anticipation._atomic import atomic_path, write_bytes_atomic
from anticipation.errors import ModelFileError

FORWARD_DIR = "forward"
DENOISER_DIR = "denoiser"


def load_anticipator(models: str | Path) -> Any:
    """The anticipator of a P1 model directory: ``forward/`` then, if present, ``denoiser/``.

    Raises:
        ModelFileError: ``models`` or its ``forward/`` is missing (the loaders check the rest).
    """
    root = Path(models)
    if not (root / FORWARD_DIR).is_dir():
        raise ModelFileError(
            f"{root}: no '{FORWARD_DIR}/' model directory; --models must hold '{FORWARD_DIR}/' "
            f"(anticipation train forward) and optionally '{DENOISER_DIR}/' "
            "(anticipation train denoiser)."
        )
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.registry import load_forward_model
    from anticipation.simulate.rollout import Anticipator

    forward = load_forward_model(root / FORWARD_DIR)
    denoiser = PatchDenoiser.load(root / DENOISER_DIR) if (root / DENOISER_DIR).is_dir() else None
    return Anticipator(forward, denoiser)


def observe_retina(scene_path: str | Path, seed: int) -> tuple[Any, Any, np.ndarray]:
    """Load a scene, render its camera image at the robot's pose and process it.

    Returns:
        ``(scene, retina, image)`` with ``image`` float32 ``(40, 40)``.
    """
    from anticipation.sensing.retina import Retina
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_scene

    scene = load_scene(scene_path)
    world = PioneerWorld(scene, seed=seed)
    retina = Retina(world.camera) if hasattr(world, "camera") else Retina()
    return scene, retina, retina.process(world.observe())


def save_sequence(
    path: str | Path,
    images: np.ndarray,
    sectors: np.ndarray,
    commands: np.ndarray,
    center: tuple[float, float],
) -> Path:
    """Write a mental image sequence atomically: GIF for ``.gif``, else ``.npz`` arrays.

    Args:
        path: output file.
        images: ``(T + 1, 40, 40)`` mental images.
        sectors: ``(T + 1, 3)`` sector distances (px) of each image.
        commands: ``(T, 2)`` mm/s.
        center: the robot centre (drawn in the GIF with the sector distances, as P1 Fig. 12).
    """
    path = Path(path)
    images = np.asarray(images, dtype=np.float32)
    if path.suffix.lower() == ".gif":
        from anticipation.experiments._p1_judgments import annotate, gif_bytes

        frames = [annotate(im, center, sec) for im, sec in zip(images, sectors, strict=True)]
        write_bytes_atomic(path, gif_bytes(frames, 0.3))
    else:
        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(
                    fh,
                    images=images,
                    sectors=np.asarray(sectors, dtype=np.float64),
                    commands=np.asarray(commands, dtype=np.float32).reshape(-1, 2),
                )
    return path


def judge(args: argparse.Namespace) -> int:
    """Handler of ``judge distance`` and ``judge dead-end``."""
    from anticipation.simulate.plans import AvoidancePlan, DistancePlan, retina_sectors
    from anticipation.simulate.search import RecursiveSearch

    scene, retina, image = observe_retina(args.scene, args.seed)
    anticipator = load_anticipator(args.models)
    sectors = retina_sectors(retina)
    start = time.perf_counter()
    out: dict[str, Any] = {"task": args.task, "scene": str(args.scene)}
    seq = None
    if args.task == "distance":
        plan = DistancePlan(max_steps=args.max_steps or DistancePlan().max_steps)
        res = plan.run(anticipator, image[None], sectors, keep=bool(args.save_sequence))
        steps = int(res.steps[0])
        out.update(
            plan="distance",
            verdict=res.verdicts[0],
            steps=steps,
            time_to_contact_s=2.0 * steps,
            travel_m=steps * plan.speed_mm_s * 2.0 / 1000.0,
        )
        if args.save_sequence:
            seq = (res.images[0], res.sectors[0], res.commands[0])
    elif args.plan == "avoid":
        plan = AvoidancePlan(max_steps=args.max_steps or AvoidancePlan().max_steps)
        res = plan.run(anticipator, image[None], sectors, keep=bool(args.save_sequence))
        out.update(plan="avoid", verdict=res.verdicts[0], steps=int(res.steps[0]))
        if args.save_sequence:
            seq = (res.images[0], res.sectors[0], res.commands[0])
    else:
        search = RecursiveSearch(max_depth=args.max_depth)
        res = search.run(anticipator, image[None], sectors)
        out.update(
            plan="search",
            max_depth=args.max_depth,
            verdict=res.verdicts[0],
            steps=int(res.steps[0]),
            computed_steps=int(res.computed_steps[0]),
            branches=int(res.nodes[0]),
            path=None if res.paths[0] is None else list(res.paths[0]),
        )
        if args.save_sequence:
            if res.commands[0] is not None:
                cmds = res.commands[0]
            else:
                path, last = res.deepest[0]
                cmds = search.path_commands(path, last)
            images = search.replay(anticipator, image, cmds)
            seq = (images, sectors(images), cmds)
    out["wall_s"] = round(time.perf_counter() - start, 4)
    if seq is not None:
        out["sequence"] = str(save_sequence(args.save_sequence, *seq, retina.robot_center))
    else:
        out["sequence"] = None
    out["ground_truth"] = {"label": scene.label, "distance_m": scene.distance_m}
    if args.json:
        print(json.dumps(out))
    else:
        verdict = out["verdict"] if args.task != "distance" else f"{out['steps']} steps"
        print(f"{args.scene}: {verdict} ({out['steps']} prediction steps, {out['wall_s']} s)")
        if seq is not None:
            print(f"mental image sequence: {out['sequence']}")
    return 0


def _int_at_least(low: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}; got {text!r}")
        return value

    return parse


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge_: argparse._SubParsersAction,
) -> None:
    """Add ``judge distance`` and ``judge dead-end``."""
    for task, text in (
        ("distance", "steps of a simulated approach at 50 mm/s to the obstacle ahead (P1 §4.1)"),
        ("dead-end", "dead end or passage by simulated avoidance or recursive search (P1 §4.2-3)"),
    ):
        p = judge_.add_parser(task, help=text, description=text)
        p.add_argument("scene", type=Path, metavar="SCENE.yaml", help="scene file")
        p.add_argument(
            "--models",
            type=Path,
            required=True,
            metavar="DIR",
            help=f"directory with {FORWARD_DIR}/ and optionally {DENOISER_DIR}/",
        )
        p.add_argument("--json", action="store_true", help="print one JSON object")
        p.add_argument(
            "--save-sequence",
            type=Path,
            default=None,
            metavar="FILE",
            help="write the mental image sequence (.gif animation, otherwise .npz arrays)",
        )
        p.add_argument("--seed", type=int, default=0, help="camera noise seed (default 0)")
        p.add_argument(
            "--max-steps",
            type=_int_at_least(1),
            default=None,
            help="step cap of the plan (default: the plan's)",
        )
        if task == "dead-end":
            p.add_argument(
                "--plan",
                choices=("avoid", "search"),
                default="avoid",
                help="obstacle avoidance (P1 §4.2, default) or recursive search (§4.3)",
            )
            p.add_argument(
                "--max-depth",
                type=_int_at_least(0),
                default=10,
                help="maximum depth of the recursive search (default 10, P1 Fig. 17)",
            )
        p.set_defaults(handler=judge, task=task)
