"""Tactile experience among brick arrangements: what P1 §5's learned policy learns from.

P1 §5 proposes that "the robot might move randomly and observe the visual effect of collisions
with obstacles". The P1 exploration dataset holds almost no frontal contact (its "too close"
rule ends a sequence before a bump, and most of its bumps fall where no image is stored:
docs/results/act.md), so a contact classifier learned from it reads bricks beside the robot as
danger and stops in front of every passage. Here the robot bumps around among walls of bricks
instead: :func:`explore_arrangements` puts it near the start of each arrangement of
:func:`~anticipation.world.validation.tactile_arenas` (their own seed; never the validation or
test set-ups), drives random commands held for 1-5 intervals (half of them drawn from the
learned plan's own candidates, so that its repertoire is well covered, the rest from P1 §3.1's
velocity set) and records what a real robot would: its retina images, the commands it sent and
whether its bumpers fired; an episode ends at the first bump. :func:`recordings_examples` labels
them as :func:`~anticipation.act.learned.recording_examples` does, and
:func:`save_examples` / :func:`load_examples` keep the labelled examples as an ``.npz``.

The world is only used as a robot here (``PioneerWorld.step``/``observe``); placing the robot
at the start of an episode is the experimenter's hand, as between P1's exploration runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from anticipation.errors import ConfigError

EXAMPLE_KEYS = ("images", "commands", "labels")
"""The arrays of a labelled-examples file (:func:`save_examples`)."""
REPERTOIRE_SHARE = 0.5
"""Share of the exploration's commands drawn from the learned plan's candidates."""


def explore_arrangements(
    scenes: Sequence[Any],
    rng: np.random.Generator,
    *,
    episodes: int = 6,
    max_commands: int = 30,
    max_hold: int = 5,
    repertoire: Any = None,
    repertoire_share: float = REPERTOIRE_SHARE,
    speed_noise_mm_s: float = 6.0,
    progress: bool | None = False,
) -> list[dict[str, np.ndarray]]:
    """Random tactile exploration near each arrangement (module docstring).

    Args:
        scenes: the arrangements (``world.validation.tactile_arenas``).
        rng: the generator of start poses, commands, holds and world seeds.
        episodes: episodes per scene; each starts at the scene's start pose moved by
            −0.15…0.45 m along x, ±0.3 m along y and turned by ±45°.
        max_commands: commands per episode at most (an episode also ends at a bump).
        max_hold: a command is held for 1..``max_hold`` intervals (2 s each).
        repertoire: ``(n, 2)`` mm/s, the commands drawn with ``repertoire_share``
            (default: ``act.learned.CANDIDATES``).
        repertoire_share: probability that a command comes from ``repertoire`` rather than
            P1 §3.1's velocity set.
        speed_noise_mm_s: the world's wheel noise (P1 §5: ±6 mm/s).
        progress: a tqdm bar over scenes (``None``: only on a terminal).

    Returns:
        One recording per episode: ``{"images" (S + 1, 40, 40), "commands" (S, 2),
        "bumped" (S,)}``, the format :func:`~anticipation.act.learned.recording_examples` reads.
    """
    from tqdm.auto import tqdm

    from anticipation.act.learned import CANDIDATES
    from anticipation.act.robot import SimulatedRobot
    from anticipation.explore.rules import p1_velocity_set
    from anticipation.sensing.retina import Retina
    from anticipation.world.pioneer import PioneerWorld

    _check_sizes(episodes, max_commands, max_hold, repertoire_share)
    rep = np.asarray(CANDIDATES if repertoire is None else repertoire, dtype=np.float64)
    vset = p1_velocity_set()
    out = []
    for scene in tqdm(scenes, desc="tactile exploration", unit="scene", disable=progress is False):
        world = PioneerWorld(
            scene, seed=int(rng.integers(1 << 31)), speed_noise_mm_s=speed_noise_mm_s
        )
        retina = Retina(world.camera)
        for _ in range(episodes):
            _place(world, scene.robot, rng)
            robot = SimulatedRobot(world)
            images, commands, bumped = [retina.process(robot.observe())], [], []
            while len(commands) < max_commands and not (bumped and bumped[-1]):
                pool = rep if rng.random() < repertoire_share else vset
                v = pool[rng.integers(len(pool))]
                for _ in range(int(rng.integers(1, max_hold + 1))):
                    hit = robot.step(float(v[0]), float(v[1])).bumped
                    images.append(retina.process(robot.observe()))
                    commands.append(v)
                    bumped.append(hit)
                    if hit or len(commands) >= max_commands:
                        break
            out.append(
                {
                    "images": np.stack(images).astype(np.float32),
                    "commands": np.asarray(commands, np.float32).reshape(-1, 2),
                    "bumped": np.asarray(bumped, dtype=bool),
                }
            )
    return out


def _check_sizes(episodes: int, max_commands: int, max_hold: int, share: float) -> None:
    for name, value in (("episodes", episodes), ("max_commands", max_commands)):
        if not (isinstance(value, int) and value >= 1):
            raise ConfigError(
                f"explore_arrangements: {name} must be an integer >= 1; got {value!r}"
            )
    if not (isinstance(max_hold, int) and max_hold >= 1):
        raise ConfigError(
            f"explore_arrangements: max_hold must be an integer >= 1; got {max_hold!r}"
        )
    if not 0.0 <= float(share) <= 1.0:
        raise ConfigError(
            f"explore_arrangements: repertoire_share must be in [0, 1]; got {share!r}"
        )


def _place(world: Any, start: Any, rng: np.random.Generator, tries: int = 50) -> None:
    """Put the robot at a random pose near ``start`` that is clear of the bricks."""
    from anticipation.errors import SceneError
    from anticipation.world.scene import Pose

    for _ in range(tries):
        pose = Pose(
            start.x + rng.uniform(-0.15, 0.45),
            start.y + rng.uniform(-0.3, 0.3),
            start.heading + math.radians(rng.uniform(-45.0, 45.0)),
        )
        try:
            world.reset(pose)
            return
        except SceneError:
            continue
    world.reset(start)


def recordings_examples(
    recordings: Sequence[dict[str, np.ndarray]], horizon: int = 2
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Labelled examples of every recording (``act.learned.recording_examples``), joined.

    A recording that labels nothing (only still commands, or one too short to tell) is skipped.

    Raises:
        ConfigError: a recording of the wrong shapes, or no recording labels anything.
    """
    from anticipation.act.learned import recording_examples

    parts = []
    for k, rec in enumerate(recordings):
        s = len(rec["commands"])
        if rec["images"].shape[:1] != (s + 1,) or rec["bumped"].shape != (s,):
            raise ConfigError(
                f"recordings_examples: recording {k} has images {rec['images'].shape}, commands "
                f"{rec['commands'].shape} and bumped {rec['bumped'].shape}; expected (S + 1, 40, "
                "40), (S, 2) and (S,)"
            )
        try:
            parts.append(recording_examples(rec["images"], rec["commands"], rec["bumped"], horizon))
        except ConfigError:  # nothing labelled in this one (its shapes were checked above)
            continue
    if not parts:
        raise ConfigError("recordings_examples: no recording has a moving command to learn from")
    images, commands, labels = (np.concatenate(z) for z in zip(*parts, strict=True))
    return images, commands, labels


def save_examples(path: Any, images: Any, commands: Any, labels: Any) -> Path:
    """Write labelled examples to ``path`` (``.npz``, atomically); returns the path."""
    from anticipation._atomic import atomic_path

    path = Path(path)
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(
            fh,
            images=np.asarray(images, np.float32),
            commands=np.asarray(commands, np.float32),
            labels=np.asarray(labels, np.float32),
        )
    return path


def load_examples(path: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read :func:`save_examples`' file: ``(images (N, 40, 40), commands (N, 2), labels (N,))``.

    Raises:
        ConfigError: not an ``.npz`` holding those three arrays with matching lengths.
    """
    from anticipation.act.learned import read_npz

    arrays = read_npz(
        path,
        EXAMPLE_KEYS,
        "labelled tactile examples",
        "images (N, 40, 40), commands (N, 2), labels (N,)",
    )
    x, c, y = (arrays[k] for k in EXAMPLE_KEYS)
    n = len(y)
    if x.shape[1:] != (40, 40) or c.shape != (n, 2) or y.shape != (n,) or len(x) != n:
        raise ConfigError(
            f"{path}: labelled tactile examples of mismatched shapes: images {x.shape} "
            f"(expected (N, 40, 40)), commands {c.shape} (N, 2), labels {y.shape} (N,)"
        )
    return x.astype(np.float32), c.astype(np.float32), y.astype(np.float32)
