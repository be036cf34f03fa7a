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

A simulation that meets no stop condition within ``--max-steps`` is *undecided*: the text says
"undecided: no stop condition within N steps", the JSON has ``"verdict": null``, ``"decided":
false`` and that sentence in ``"reason"``. A forward model no better than "image unchanged" in
the judged scene (``_model_check.py``) gives a warning on stderr and in ``"warnings"``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.cli import _checks as C
from anticipation.errors import ModelFileError

FORWARD_DIR = "forward"
DENOISER_DIR = "denoiser"
MAX_STEPS = 10_000
"""The largest ``--max-steps`` (P1 needed 265 steps for all 16 dead-end set-ups together)."""
MAX_DEPTH = 16
"""The largest ``--max-depth`` (P1 Fig. 16 sweeps to 12, the paper-scale reproduction to 14)."""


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
    from anticipation.models.io import optional_model_dir
    from anticipation.simulate import load_anticipator as load

    sub = optional_model_dir(root, DENOISER_DIR)  # a file named denoiser is refused
    return load(root / FORWARD_DIR, sub)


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
    from anticipation._atomic import atomic_path, write_bytes_atomic

    path = Path(path)
    images = np.asarray(images, dtype=np.float32)
    if path.suffix.lower() == ".gif":
        from anticipation.experiments.p1 import annotate, gif_bytes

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

    if args.save_sequence is not None:
        C.check_out(args.save_sequence, "file", force=True, option="--save-sequence")
    scene, retina, image = observe_retina(args.scene, args.seed)
    anticipator = load_anticipator(args.models)
    from anticipation.cli._model_check import under_training_warning, warn

    forward = getattr(anticipator, "forward", None)
    where = str(Path(args.models) / FORWARD_DIR)
    warning = under_training_warning(scene, retina, forward, args.seed, where)
    warnings = warn([warning] if warning else [])
    sectors = retina_sectors(retina)
    start = time.perf_counter()
    out: dict[str, Any] = {"task": args.task, "scene": str(args.scene)}
    seq = cap = None
    if args.task == "distance":
        plan = DistancePlan(max_steps=args.max_steps or DistancePlan().max_steps)
        cap = plan.max_steps
        res = plan.run(anticipator, image[None], sectors, keep=bool(args.save_sequence))
        steps = int(res.steps[0])
        reached = res.verdicts[0] is not None
        out.update(
            plan="distance",
            verdict=res.verdicts[0],
            steps=steps,
            time_to_contact_s=2.0 * steps if reached else None,
            travel_m=steps * plan.speed_mm_s * 2.0 / 1000.0 if reached else None,
        )
        if args.save_sequence:
            seq = (res.images[0], res.sectors[0], res.commands[0])
    elif args.plan == "avoid":
        plan = AvoidancePlan(max_steps=args.max_steps or AvoidancePlan().max_steps)
        cap = plan.max_steps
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
    out["decided"] = out["verdict"] is not None
    out["reason"] = None if out["decided"] else f"undecided: no stop condition within {cap} steps"
    out["warnings"] = warnings
    if args.json:
        print(json.dumps(out))
    else:
        took = f"{out['steps']} prediction steps, {out['wall_s']} s"
        print(f"{args.scene}: {_verdict_text(out)} ({took})")
        if seq is not None:
            print(f"mental image sequence: {out['sequence']}")
    return 0


def _verdict_text(out: dict[str, Any]) -> str:
    """The verdict for a reader: undecided, the distance in steps, or the judgment."""
    if not out["decided"]:
        return out["reason"]
    if out["task"] == "distance":
        return (
            f"obstacle reached after {out['steps']} steps of 10 cm (about {out['travel_m']:.1f} m)"
        )
    return out["verdict"].replace("_", " ")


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
        C.add_seed(p, "camera noise seed")
        C.add_device(p)
        p.add_argument(
            "--max-steps",
            type=C.int_in(1, MAX_STEPS),
            default=None,
            help=f"step cap of the plan, 1..{MAX_STEPS} (default: distance 60, avoid 200)",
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
                type=C.int_in(0, MAX_DEPTH),
                default=10,
                help=f"maximum depth of the recursive search, 0..{MAX_DEPTH} (default 10, P1 "
                "Fig. 17; its cost grows exponentially)",
            )
        p.set_defaults(handler=judge, task=task)
