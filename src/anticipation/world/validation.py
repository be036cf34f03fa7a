"""Validation scenes: set-ups of the papers' kinds with other layouts and seeds (for tuning).

Hyperparameters, thresholds and sizes are chosen on these scenes, never on the shipped test
set-ups (P1 Figs. 8 and 11, P2's circle). Each generator draws its layouts from a seeded
generator, so a seed fixes the set; the default seeds differ from everything the shipped scenes
were built with, and the families are the shipped ones' *kinds* with different parameters:

* :func:`validation_arenas`: training-like ovals (P1 Fig. 3's 1.6 × 1.1 m border) with 8-12
  bricks placed at random (random NF orientation and yaw), for chains of mental steps.
* :func:`validation_deadends`: pockets, corridors, V's, funnels, sparse rows, horseshoes and
  arcs, with random widths, depths, gaps, radii and robot headings; each set-up's label is
  checked against P1 §4.2's avoidance rules run on the true geometry
  (:func:`~anticipation.world.scenes._generate.avoidance_verdict`): a set-up whose ground-truth
  run disagrees with its kind, or touches a brick, is drawn again.
* :func:`tactile_arenas`: the same families from another seed, for the robot to bump around
  in (the learned avoidance policy's tactile experience, ``act.tactile``), not for tuning.
* :func:`validation_distances`: one obstacle ahead at P1 Fig. 8's distances, in random
  orientations, with distractors placed at random outside the robot's corridor.
* :func:`validation_circles` and :func:`validation_goal_seeds`: P2's goal sets (P2 §3.2,
  Table 1): circles of bricks standing on end like P2 Fig. 1's, with another inner radius,
  brick count, spacing and brick angles, the robot near the centre with a random heading; and
  one goal seed per circle, from a stream of its own (see :func:`validation_goal_seeds`).

Ground truth (``label``, ``distance_m``) is carried by the scenes for scoring only.
"""

from __future__ import annotations

import math

import numpy as np

from anticipation.world.scene import NF_ORIENTATIONS, Border, Brick, Pose, Scene, validate_scene

ARENA = Border(shape="oval", a=1.6, b=1.1)
ORIENTATIONS = tuple(NF_ORIENTATIONS.values())
DEADEND_KINDS = (
    ("pocket", "dead_end"),
    ("corridor", "passage"),
    ("v", "dead_end"),
    ("funnel", "passage"),
    ("sparse", "dead_end"),
    ("sparse-corridor", "passage"),
    ("horseshoe", "dead_end"),
    ("arc-exit", "passage"),
)
"""(kind, label) of the dead-end validation families (the kinds of P1 Fig. 11's set-ups)."""


def _valid(scene: Scene) -> bool:
    try:
        validate_scene(scene)
    except Exception:  # noqa: BLE001 - an invalid draw is simply drawn again
        return False
    return True


def validation_arenas(seed: int = 7001, n: int = 4) -> list[Scene]:
    """``n`` oval arenas with 8-12 randomly placed bricks each (label ``none``)."""
    rng = np.random.default_rng(seed)
    scenes: list[Scene] = []
    while len(scenes) < n:
        bricks: list[Brick] = []
        for _ in range(int(rng.integers(8, 13))):
            for _try in range(200):
                t = rng.uniform(0, 2 * math.pi)
                r = rng.uniform(0.35, 0.9)
                x, y = r * ARENA.a * math.cos(t), r * ARENA.b * math.sin(t)
                size = ORIENTATIONS[int(rng.integers(len(ORIENTATIONS)))]
                cand = Brick(float(x), float(y), float(rng.uniform(0, math.pi)), tuple(size))
                trial = Scene(
                    name="tmp", robot=Pose(0.0, 0.0, 0.0), bricks=(*bricks, cand), border=ARENA
                )
                if _valid(trial):
                    bricks.append(cand)
                    break
        scene = Scene(
            name=f"validation-arena-{len(scenes) + 1}",
            robot=Pose(0.0, 0.0, float(rng.uniform(-math.pi, math.pi))),
            bricks=tuple(bricks),
            border=ARENA,
            label="none",
            description=f"validation arena (seed {seed}): {len(bricks)} bricks at random",
        )
        if _valid(scene):
            scenes.append(scene)
    return scenes


def _wall(p0, p1, n: int, size) -> list[Brick]:
    """``n`` bricks with their long axis along ``p0 -> p1``, evenly spaced, outer ends at both."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    span = float(np.hypot(*d))
    u = d / span
    yaw = math.atan2(u[1], u[0])
    length = size[0]
    gap = (span - n * length) / max(n - 1, 1)
    out = []
    for k in range(n):
        c = p0 + u * (length / 2 + k * (length + gap))
        out.append(Brick(float(c[0]), float(c[1]), yaw, tuple(size)))
    return out


def _mirror(bricks: list[Brick]) -> list[Brick]:
    return [Brick(b.x, -b.y, -b.yaw, b.size) for b in reversed(bricks)]


def _arrangement(kind: str, rng: np.random.Generator) -> list[Brick]:
    """One random arrangement of ``kind`` (open towards −x, the robot's axis at the origin)."""
    on_edge, on_end = NF_ORIENTATIONS["on_edge"], NF_ORIENTATIONS["on_end"]
    reach = rng.uniform(0.95, 1.10)  # where the end wall or the exit begins (m ahead)
    x0 = rng.uniform(0.30, 0.40)
    if kind in ("pocket", "corridor"):
        c = rng.uniform(0.40, 0.52) + on_edge[1] / 2
        side = _wall((x0, c), (reach, c), 3, on_edge)
        end = []
        if kind == "pocket":
            x_end = reach + on_edge[1] / 2
            end = _wall((x_end, c - 0.05), (x_end, 0.05 - c), 3, on_edge)
        return side + end + _mirror(side)
    if kind in ("v", "funnel"):
        mouth = rng.uniform(0.65, 0.85)
        exit_half = rng.uniform(0.10, 0.16) if kind == "v" else rng.uniform(0.45, 0.55)
        left = _wall((x0, mouth), (reach, exit_half), 3, on_edge)
        return left + _mirror(left)
    if kind in ("sparse", "sparse-corridor"):
        c = rng.uniform(0.45, 0.55) + on_end[1] / 2
        xs = np.linspace(x0 + 0.1, reach - 0.05, 3)
        side = [Brick(float(x), float(c), 0.0, tuple(on_end)) for x in xs]
        end = []
        if kind == "sparse":
            ys = np.linspace(c - 0.12, 0.12 - c, 4)
            end = [Brick(float(reach + 0.05), float(y), math.pi / 2, tuple(on_end)) for y in ys]
        return side + end + _mirror(side)
    r = rng.uniform(0.50, 0.60)
    cx = reach - r + on_end[1] / 2
    angles = range(80, -81, -20) if kind == "horseshoe" else (80, 60, -60, -80)
    return [
        Brick(
            float(cx + r * math.cos(math.radians(t))),
            float(r * math.sin(math.radians(t))),
            math.radians(t + 90.0),
            tuple(on_end),
        )
        for t in angles
    ]


def validation_deadends(seed: int = 7101, per_kind: int = 2) -> list[Scene]:
    """``per_kind`` set-ups of each of :data:`DEADEND_KINDS`, labels checked (module docstring)."""
    return _deadend_setups(seed, per_kind, "validation")


def tactile_arenas(seed: int = 7601, per_kind: int = 3) -> list[Scene]:
    """Brick arrangements to *explore* among, not to judge: the robot's tactile experience.

    The same families as :func:`validation_deadends`, drawn from another seed (7601; the
    validation set-ups use 7101, the shipped test set-ups are hand-made), for P1 §5's learned
    avoidance policy (``act.tactile``): the robot bumps around in them at random and learns
    from its bumpers which commands hit a wall of bricks. Nothing is chosen on them.
    """
    return _deadend_setups(seed, per_kind, "tactile")


def _deadend_setups(seed: int, per_kind: int, family: str) -> list[Scene]:
    from anticipation.world.scenes._generate import avoidance_verdict

    rng = np.random.default_rng(seed)
    scenes: list[Scene] = []
    for kind, label in DEADEND_KINDS:
        made = 0
        while made < per_kind:
            heading = float(rng.choice([-1, 1]) * rng.uniform(0.0, 25.0))
            scene = Scene(
                name=f"{family}-deadend-{kind}-{made + 1}",
                robot=Pose(0.0, 0.0, math.radians(heading)),
                bricks=tuple(_arrangement(kind, rng)),
                label=label,
                description=f"{family} {kind} (seed {seed}), heading {heading:.1f} deg",
            )
            if not _valid(scene):
                continue
            verdict, _, contact = avoidance_verdict(scene)
            if verdict == label and not contact:
                scenes.append(scene)
                made += 1
    return scenes


def validation_distances(seed: int = 7201) -> list[Scene]:
    """An obstacle ahead at 0.20-0.85 m (5 cm steps) with random orientation and distractors."""
    from anticipation.world.robot import PIONEER_LENGTH

    rng = np.random.default_rng(seed)
    front = PIONEER_LENGTH / 2
    scenes: list[Scene] = []
    for k, d in enumerate(np.arange(0.20, 0.851, 0.05)):
        while True:
            size = ORIENTATIONS[int(rng.integers(len(ORIENTATIONS)))]
            yaw = float(rng.uniform(0, math.pi))
            # the brick's near face at distance d ahead of the front bumper (axis-aligned
            # extent along x of the rotated footprint)
            half_x = 0.5 * (abs(size[0] * math.cos(yaw)) + abs(size[1] * math.sin(yaw)))
            target = Brick(float(front + d + half_x), 0.0, yaw, tuple(size))
            extra = []
            for _ in range(2):
                side = rng.choice([-1, 1])
                extra.append(
                    Brick(
                        float(rng.uniform(0.4, 1.0)),
                        float(side * rng.uniform(0.45, 0.8)),
                        float(rng.uniform(0, math.pi)),
                        tuple(ORIENTATIONS[int(rng.integers(len(ORIENTATIONS)))]),
                    )
                )
            scene = Scene(
                name=f"validation-distance-{k + 1:02d}",
                robot=Pose(0.0, 0.0, 0.0),
                bricks=(target, *extra),
                label="none",
                distance_m=float(round(d, 4)),
                description=f"validation distance set-up (seed {seed}): obstacle {d:.2f} m ahead",
            )
            if _valid(scene):
                scenes.append(scene)
                break
    return scenes


def spin_start_poses(scene: Scene, rng: np.random.Generator, n: int) -> list[Pose]:
    """Up to ``n`` random poses inside ``scene``'s arena from which the robot can turn on the spot.

    Drawn uniformly in the inner 80 % of the oval (the unit square without a border), heading
    uniform; a pose is kept when the robot touches no brick and its clearance to the nearest
    brick is 0.3-0.9 m (close enough to see bricks, clear enough to spin). Used by the
    experiments that score mental turns against the world's (P1 Figs. 7 and 14, ``p1.chains``).
    """
    from anticipation.world.robot import brick_clearance, overlap

    poses: list[Pose] = []
    a, b = (scene.border.a, scene.border.b) if scene.border is not None else (1.0, 1.0)
    for _ in range(20_000):
        if len(poses) == n:
            break
        x, y = rng.uniform(-a, a), rng.uniform(-b, b)
        if (x / a) ** 2 + (y / b) ** 2 > 0.8:
            continue
        pose = Pose(x, y, rng.uniform(-math.pi, math.pi))
        if overlap(scene, pose) is None and 0.3 <= brick_clearance(scene, pose) <= 0.9:
            poses.append(pose)
    return poses


# --------------------------------------------------------------------------------------------
# P2's goal sets: circles of bricks (P2 Fig. 1's kind) and goal seeds (P2 §3.2)
# --------------------------------------------------------------------------------------------

P2_INNER_RADIUS_M = (0.85, 0.95)
"""Inner radius range of the validation circles (m; P2 Fig. 1: 0.90).

The robot learns only in P2's circle (``p2-train``), so a validation circle keeps the sector
values P2's camera reads inside what that exploration saw: from near the centre of these
circles the sectors read a few px less or more than in P2's, still inside the training data's
range and around P2 §3.2's goals (50-65 px); ``docs/results/p2.md`` gives the numbers."""
P2_BRICKS = (13, 17)
"""Fewest and most bricks of a validation circle (P2 Fig. 1: 15)."""
P2_MAX_GAP_DEG = 32.0
"""Largest angle between neighbouring bricks, seen from the circle's centre: under one sensor
sector's 36 deg, so that no sector looks out of the circle through a gap (P2 §2.2's data
never see past the bricks)."""
P2_START_OFFSET_M = 0.10
"""Largest distance of the robot's start from the circle's centre (m; P2 §3.2 starts at it)."""


def validation_circles(seed: int = 7301, n: int = 3) -> list[Scene]:
    """``n`` circles of bricks of P2 Fig. 1's kind with other layouts (the robot near the centre).

    Each circle draws an inner radius from a third of :data:`P2_INNER_RADIUS_M` (the lower,
    upper and middle third in turn, so that any three circles span it), a brick count from
    :data:`P2_BRICKS`, a random phase, and per brick an angular jitter of up to a fifth of the
    spacing, a radial offset of up to ±2 cm and a yaw of up to ±10 deg off the tangent; the
    bricks stand on end with their 0.115 m face towards the centre, as P2's. A draw whose bricks
    overlap, or whose largest gap exceeds :data:`P2_MAX_GAP_DEG`, is drawn again. The circle is
    centred at the origin; the robot starts within :data:`P2_START_OFFSET_M` of it, heading
    uniform. The first ``k`` circles of a seed do not depend on ``n`` (so the scales' sets nest).
    """
    on_end = NF_ORIENTATIONS["on_end"]
    rng = np.random.default_rng(seed)
    scenes: list[Scene] = []
    while len(scenes) < n:
        lo, hi = P2_INNER_RADIUS_M
        third = (hi - lo) / 3
        low = lo + third * (0, 2, 1)[len(scenes) % 3]  # small, large, middle, small, ...
        r_in = float(rng.uniform(low, low + third))
        count = int(rng.integers(P2_BRICKS[0], P2_BRICKS[1] + 1))
        spacing = 360.0 / count
        angles = (
            rng.uniform(0.0, spacing)
            + spacing * np.arange(count)
            + rng.uniform(-0.2, 0.2, count) * spacing
        )
        radial = r_in + on_end[1] / 2 + rng.uniform(-0.02, 0.02, count)
        yaw_off = rng.uniform(-10.0, 10.0, count)
        off_r = P2_START_OFFSET_M * math.sqrt(float(rng.uniform()))
        off_t = float(rng.uniform(-math.pi, math.pi))
        heading = float(rng.uniform(-math.pi, math.pi))
        gaps = np.diff(np.sort(angles % 360.0), append=np.sort(angles % 360.0)[0] + 360.0)
        if gaps.max() > P2_MAX_GAP_DEG:
            continue
        bricks = tuple(
            Brick(
                float(r * math.cos(math.radians(t))),
                float(r * math.sin(math.radians(t))),
                float(math.radians(t + 90.0 + dy)),
                tuple(on_end),
            )
            for t, r, dy in zip(angles, radial, yaw_off, strict=True)
        )
        scene = Scene(
            name=f"validation-circle-{len(scenes) + 1}",
            robot=Pose(off_r * math.cos(off_t), off_r * math.sin(off_t), heading),
            bricks=bricks,
            description=(
                f"validation circle (seed {seed}): {count} bricks on end, inner radius "
                f"{r_in:.3f} m, centred at the origin; the robot {off_r:.3f} m from the centre"
            ),
        )
        if _valid(scene):
            scenes.append(scene)
    return scenes


def validation_goal_seeds(seed: int = 7301, n: int = 3) -> list[int]:
    """``n`` goal seeds for the validation circles (one per circle, the k-th for the k-th).

    A stream of its own: ``numpy.random.default_rng([seed, 2])`` (the circles use
    ``default_rng(seed)``), drawn one at a time in [2**40, 2**62), so that the first ``k``
    seeds do not depend on ``n``. ``p2.table1``'s goals come from the run's seed and from
    :func:`~anticipation.experiments._keys.derive_seed` of it; a validation seed never depends on
    the run's seed, so the validation goals stay the same when the test runs change.
    """
    rng = np.random.default_rng([seed, 2])
    return [int(rng.integers(2**40, 2**62)) for _ in range(n)]
