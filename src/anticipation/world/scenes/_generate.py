"""Generate the shipped scene files of P1 Figs. 3, 8, 11 and P2 Fig. 1.

Run ``python -m anticipation.world.scenes._generate`` from a source checkout to rewrite the YAML
files beside this script (deterministic; the files are committed). The geometry claims are
checked by ``tests/world/test_shipped_scenes.py``; :func:`avoidance_verdict` (a ground-truth
version of P1 §4.2's obstacle-avoidance rules on the true geometry) is used by that test to show
that the dead ends cannot be escaped through their entrance and the passages can be passed.

Conventions: the robot's rotation axis is at the origin unless stated; lengths in metres, yaw
in degrees; German NF bricks (0.240 x 0.115 x 0.071 m) lying, on edge or on end
(:data:`~anticipation.world.scene.NF_ORIENTATIONS`). The papers' figures are not available (only
their captions), so every arrangement below is a reconstruction from the text; each file's
``description`` says which figure it stands for and what was chosen.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from anticipation.world.robot import PIONEER_LENGTH, move, sector_distances
from anticipation.world.scene import (
    NF_ORIENTATIONS,
    Border,
    Brick,
    Pose,
    Scene,
    save_scene,
    validate_scene,
)

HERE = Path(__file__).resolve().parent
LYING, ON_EDGE, ON_END = (NF_ORIENTATIONS[k] for k in ("lying", "on_edge", "on_end"))
FRONT = PIONEER_LENGTH / 2  # the front bumper's distance ahead of the rotation axis (m)

# P1 §4.2 thresholds, in metres beyond the front-bumper radius: the physical meaning of P1's
# 6, 7, 8, 11 and 20 px by the feasibility calibration quoted in issue 2 (17, 20, 26, 40, 100 cm).
STOP_FRONT, SPIN, STOP_ALL, GENTLE, FREE = 0.17, 0.20, 0.26, 0.40, 1.00


def brick(x: float, y: float, yaw_deg: float, size=LYING) -> Brick:
    """A brick with centre ``(x, y)`` (m), yaw in degrees and ``size`` (an NF orientation)."""
    return Brick(
        float(round(x, 4)) + 0.0, float(round(y, 4)) + 0.0, math.radians(yaw_deg + 0.0), tuple(size)
    )


def wall(p0, p1, n: int, size=LYING) -> list[Brick]:
    """``n`` bricks with their long axis along the segment ``p0 -> p1``, evenly spaced.

    The first brick's outer end is at ``p0``, the last one's at ``p1``; the gaps between
    neighbours are equal: ``(|p1 - p0| - n * length) / (n - 1)``.
    """
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    span = float(np.hypot(*d))
    u = d / span
    yaw = math.degrees(math.atan2(u[1], u[0]))
    length = size[0]
    step = (span - length) / (n - 1) if n > 1 else 0.0
    return [brick(*(p0 + u * (length / 2 + i * step)), yaw, size) for i in range(n)]


# ---------------------------------------------------------------------------------------------
# P1 Fig. 3: four training arenas inside an oval border
# ---------------------------------------------------------------------------------------------

ARENA = Border(1.6, 1.1)


def _on_ellipse(t_deg: float, scale: float) -> tuple[float, float]:
    t = math.radians(t_deg)
    return scale * ARENA.a * math.cos(t), scale * ARENA.b * math.sin(t)


START = {
    "train-1": Pose(0.0, 0.0, 0.0),
    "train-2": Pose(0.0, 0.0, 0.0),
    "train-3": Pose(0.0, 0.0, 0.0),
    "train-4": Pose(0.0, 0.0, 0.0),
}
"""Start poses of the training arenas (clear of every brick)."""


def training_scenes() -> list[Scene]:
    """Four different arrangements in the 1.6 x 1.1 m (semi-axes) oval of P1 Fig. 3."""
    fig = "P1 Fig. 3 (training environments; the robot moved only inside the oval border)"
    out = []
    # 1: single standing and lying bricks scattered around the arena, the middle free.
    b1 = [
        brick(0.95, 0.45, 0.0, ON_END),
        brick(0.95, -0.50, 30.0, LYING),
        brick(-0.95, 0.50, 60.0, ON_EDGE),
        brick(-0.95, -0.45, 0.0, ON_END),
        brick(0.0, 0.85, 0.0, LYING),
        brick(0.0, -0.85, 90.0, ON_EDGE),
        brick(1.40, 0.0, 90.0, ON_END),
        brick(-1.40, 0.0, 90.0, LYING),
    ]
    out.append(("train-1", "single bricks (on end, lying, on edge) scattered around", b1))
    # 2: short walls of two bricks.
    b2 = (
        wall((0.75, -0.25), (0.75, 0.25), 2, ON_EDGE)
        + wall((-0.75, 0.25), (-0.75, -0.25), 2, ON_EDGE)
        + wall((-0.30, 0.90), (0.30, 0.90), 2, LYING)
        + wall((0.30, -0.90), (-0.30, -0.90), 2, LYING)
    )
    out.append(("train-2", "four short walls of two bricks each", b2))
    # 3: bricks lining the border.
    b3 = [brick(*_on_ellipse(t, 0.92), t + 90, LYING) for t in range(0, 360, 30)]
    out.append(("train-3", "twelve lying bricks lining the border", b3))
    # 4: corners (L shapes) and single bricks.
    b4 = (
        [brick(0.85, 0.45, 0.0), brick(0.6725, 0.5675, 90.0)]
        + [brick(-0.85, -0.45, 0.0), brick(-0.6725, -0.5675, 90.0)]
        + [brick(-0.8, 0.55, 30.0, ON_EDGE), brick(0.8, -0.55, 30.0, ON_EDGE)]
        + [brick(1.35, 0.0, 90.0, LYING), brick(-1.35, 0.0, 90.0, LYING)]
    )
    out.append(("train-4", "two L-shaped corners and four single bricks", b4))
    scenes = []
    for name, what, bricks in out:
        scenes.append(
            Scene(
                name=f"p1-{name}",
                robot=START[name],
                bricks=tuple(bricks),
                border=ARENA,
                label="none",
                description=f"{fig}: {what}. Reconstructed layout (the figure is not available).",
            )
        )
    return scenes


# ---------------------------------------------------------------------------------------------
# P1 Fig. 8: distance estimation, setups 1 and 2
# ---------------------------------------------------------------------------------------------

DISTRACTORS = (brick(0.70, 0.50, 90.0, ON_END), brick(0.70, -0.50, 90.0, ON_END))
"""Two standing side obstacles, outside the robot's 0.505 m corridor (|y| - 0.0575 > 0.2525)."""


def distance_scenes() -> list[Scene]:
    """Setup 1 (standing brick, 20..85 cm) and setup 2 (lying brick, 22.5..82.5 cm)."""
    scenes = []
    for setup, size, cms in ((1, ON_END, range(200, 851, 50)), (2, LYING, range(225, 826, 50))):
        what = "a brick standing on end" if setup == 1 else "a lying brick"
        for mm in cms:
            d = mm / 1000
            depth = size[1]  # yaw 90 deg: the brick's width points along the robot's heading
            front = brick(FRONT + d + depth / 2, 0.0, 90.0, size)
            scenes.append(
                Scene(
                    name=f"p1-distance-setup{setup}-{mm / 10:g}cm",
                    robot=Pose(0.0, 0.0, 0.0),
                    bricks=(front, *DISTRACTORS),
                    label="none",
                    distance_m=d,
                    description=(
                        f"P1 Fig. 8, setup {setup}: {what} straight ahead, {mm / 10:g} cm from "
                        "the robot's front bumper to its near face; two standing bricks at "
                        "(0.70, +-0.50) m only distract (P1 §4.1)."
                    ),
                )
            )
    return scenes


# ---------------------------------------------------------------------------------------------
# P1 Fig. 11: dead ends and passages
# ---------------------------------------------------------------------------------------------


DEADEND_REACH = 1.10
"""x (m, from the rotation axis) of the near face of every closing wall and of every exit gap
of P1 Fig. 11: 0.787 m ahead of the front bumper, well inside the retina's range (about
0.95 m; 85 cm reads about 18.5 px, see ``docs/calibration.json``), so the start image alone
shows whether the arrangement is closed or open."""


def _u(half_width: float, closed: bool) -> list[Brick]:
    """A straight pocket (closed) or corridor (open) of bricks on edge.

    The side walls' inner faces are ``half_width`` left and right of the robot's axis and run
    from x = 0.35 m to :data:`DEADEND_REACH`; the end wall (when ``closed``) has its near face
    at x = :data:`DEADEND_REACH`, flush with the side walls' ends.
    """
    c = half_width + ON_EDGE[1] / 2
    side = wall((0.35, c), (DEADEND_REACH, c), 3, ON_EDGE)
    x_end = DEADEND_REACH + ON_EDGE[1] / 2
    end = wall((x_end, half_width - 0.03), (x_end, 0.03 - half_width), 3, ON_EDGE) if closed else []
    return side + end + _mirror(side)


def _sparse(half_width: float, closed: bool) -> list[Brick]:
    """Single bricks standing on end along two lines (and across the end when ``closed``).

    The side bricks' inner faces are ``half_width`` from the axis, at x = 0.45, 0.75, 1.05 m;
    the end row's near faces at x = :data:`DEADEND_REACH` - 0.0155 m.
    """
    c = half_width + ON_END[1] / 2
    side = [brick(x, c, 0.0, ON_END) for x in (0.45, 0.75, 1.05)]
    x_end = DEADEND_REACH - 0.0155 + ON_END[1] / 2
    ys = (0.36, 0.12, -0.12, -0.36)
    end = [brick(x_end, y, 90.0, ON_END) for y in ys] if closed else []
    return side + end + _mirror(side)


def _arc(radius: float, centre_x: float, angles_deg) -> list[Brick]:
    """Bricks standing on end at ``angles_deg`` on a circle around ``(centre_x, 0)``.

    Each brick's centre lies on the circle, its 0.115 m face tangent to it.
    """
    return [
        brick(
            centre_x + radius * math.cos(math.radians(t)),
            radius * math.sin(math.radians(t)),
            t + 90.0,
            ON_END,
        )
        for t in angles_deg
    ]


def _mirror(bricks: list[Brick]) -> list[Brick]:
    """The mirror images (y -> -y) of ``bricks``, in reverse order (to continue a wall)."""
    return [brick(b.x, -b.y, -math.degrees(b.yaw), b.size) for b in reversed(bricks)]


def _deadend_arrangements() -> list[tuple[str, str, list[Brick], str]]:
    """The 8 arrangements ``(key, label, bricks in order along the walls, what)``.

    Four dead ends, each followed by its passage twin (the same kind of walls with an exit
    wider than the robot). All open towards -x; the robot's axis at the origin. What closes a
    dead end (its end wall) or opens a passage (its exit gap) begins at x <= :data:`DEADEND_REACH`,
    i.e. at most 0.787 m ahead of the front bumper, inside the retina's range (0.95 m): a
    dead end's start image differs clearly from every passage's (checked by
    ``tests/world/test_shipped_scenes.py``). The dead ends are narrow (at most 1.5 m across):
    whenever the §4.2 rules make the robot spin away from a near wall, its front meets another
    wall (front sector <= 17 cm) before it could face the entrance, so the simulation stops
    with 'dead end' (checked with :func:`avoidance_verdict`).
    """
    reach = DEADEND_REACH
    v_left = wall((0.35, 0.70), (reach, 0.14), 3, ON_EDGE)
    funnel_left = wall((0.35, 0.80), (reach, 0.50), 3, ON_EDGE)
    r = 0.55
    return [
        ("u", "dead_end", _u(0.45, True), "a straight pocket 0.90 m wide of bricks on edge"),
        ("corridor", "passage", _u(0.45, False), "the pocket without its end wall: a corridor"),
        ("v", "dead_end", v_left + _mirror(v_left), "a V of bricks on edge closing to a slot"),
        ("funnel", "passage", funnel_left + _mirror(funnel_left), "a funnel with a wide exit"),
        ("sparse", "dead_end", _sparse(0.5, True), "a pocket of single bricks standing on end"),
        ("sparse-corridor", "passage", _sparse(0.5, False), "the sparse pocket without its end"),
        (
            "horseshoe",
            "dead_end",
            _arc(r, reach - r + ON_END[1] / 2, range(80, -81, -20)),
            f"a horseshoe of 9 bricks on end, radius {r} m",
        ),
        (
            "arc-exit",
            "passage",
            _arc(r, reach - r + ON_END[1] / 2, (80, 60, -60, -80)),
            f"the horseshoe (radius {r} m) without its 5 middle bricks: a wide exit ahead",
        ),
    ]


DEADEND_HEADINGS_DEG = (0.0, 20.0)
"""The two robot headings of each arrangement (P1 Fig. 11: 'facing in different directions');
the second is +20 deg for the first two rows and -20 deg for the last two."""


def deadend_scenes() -> list[Scene]:
    """The 16 setups of P1 Fig. 11.

    Numbered row by row of a 4 x 4 grid whose first two columns are the dead ends (as the
    caption says): setups ``4r+1, 4r+2`` are dead end ``r`` at the two headings, ``4r+3, 4r+4``
    its passage twin. Setup 16 (P1 Figs. 12, 17) is thus a passage, as in the paper.
    """
    scenes = []
    for i, (key, label, bricks, what) in enumerate(_deadend_arrangements()):
        row, twin = divmod(i, 2)
        sign = 1 if row < 2 else -1
        for j, heading in enumerate(DEADEND_HEADINGS_DEG):
            setup = 4 * row + 2 * twin + j + 1
            heading = sign * heading
            scene = Scene(
                name=f"p1-deadend-{setup:02d}-{key}",
                robot=Pose(0.0, 0.0, math.radians(heading)),
                bricks=tuple(bricks),
                label=label,
                description=(
                    f"P1 Fig. 11, setup {setup} ({label.replace('_', ' ')}): {what}; the robot "
                    f"at the entrance, heading {heading:g} deg. Bricks are listed in order "
                    "along the walls, so consecutive bricks bound the gaps. Reconstructed "
                    "layout (the figure is not available)."
                ),
            )
            scenes.append(scene)
    return sorted(scenes, key=lambda s: s.name)


def avoidance_command(left: float, front: float, right: float) -> tuple[float, float]:
    """P1 §4.2's rule for the next wheel speeds (mm/s) from the three frontal sectors.

    Args:
        left: distance (m) beyond the front-bumper radius to the nearest brick in the left 36°
            sector (``inf`` when the sector is empty).
        front: the same for the front sector (m).
        right: the same for the right sector (m).

    Returns:
        ``(v_left, v_right)`` in mm/s: a spin away from an obstacle within :data:`SPIN`, a
        gentle turn away from one within :data:`STOP_ALL` .. :data:`GENTLE`, else straight on.
        The stop conditions ('dead end', 'passage') are checked by :func:`avoidance_verdict`.
    """
    if right <= SPIN and right < left:
        return -30.0, 30.0  # obstacle on the right: spin left
    if left <= SPIN and left < right:
        return 30.0, -30.0
    if STOP_ALL <= right <= GENTLE and right < left:
        return 20.0, 50.0  # turn leftward
    if STOP_ALL <= left <= GENTLE and left < right:
        return 50.0, 20.0
    return 60.0, 60.0


def avoidance_verdict(
    scene: Scene,
    max_steps: int = 60,
    rng: np.random.Generator | None = None,
    noise_mm_s: float = 0.0,
) -> tuple[str, list[Pose], bool]:
    """Run P1 §4.2's obstacle-avoidance rules on the true geometry (ground truth).

    The sector distances are :func:`~anticipation.world.robot.sector_distances` minus the
    front-bumper radius, compared with P1's pixel thresholds in metres (module constants);
    :func:`avoidance_command` picks the wheel speeds. The moves are executed by
    :func:`~anticipation.world.robot.move` (contact stops), with speed noise when ``rng`` and
    ``noise_mm_s`` are given.

    Returns:
        ``(verdict, poses, contact)``: ``"dead_end"`` (front sector within :data:`STOP_FRONT`
        or all three within :data:`STOP_ALL`), ``"passage"`` (all three beyond :data:`FREE`)
        or ``"undecided"`` after ``max_steps`` 2 s steps, the poses visited, and whether any
        step touched a brick.
    """
    pose = scene.robot
    poses = [pose]
    contact = False
    for _ in range(max_steps):
        left, front, right = sector_distances(scene, pose) - FRONT
        if front <= STOP_FRONT or max(left, front, right) <= STOP_ALL:
            return "dead_end", poses, contact
        if min(left, front, right) >= FREE:
            return "passage", poses, contact
        res = move(
            scene, pose, *avoidance_command(left, front, right), rng=rng, noise_mm_s=noise_mm_s
        )
        contact |= res.contact
        pose = res.pose
        poses.append(pose)
    return "undecided", poses, contact


# ---------------------------------------------------------------------------------------------
# P2 Fig. 1: the circle of 15 bricks
# ---------------------------------------------------------------------------------------------

CIRCLE_INNER_DIAMETER = 1.80
"""P2 §2.2: inner diameter of the circle of bricks (m)."""


def circle_scene() -> Scene:
    """15 bricks standing on end, their wide faces 0.90 m from the centre (P2 §2.1-2.2)."""
    r = CIRCLE_INNER_DIAMETER / 2 + ON_END[1] / 2
    bricks = [
        brick(r * math.cos(math.radians(t)), r * math.sin(math.radians(t)), t + 90.0, ON_END)
        for t in np.arange(15) * 24.0
    ]
    return Scene(
        name="p2-circle",
        robot=Pose(0.0, 0.0, 0.0),
        bricks=tuple(bricks),
        label="center",
        description=(
            "P2 Fig. 1 and §2.2: 15 red bricks in a circle of inner diameter 1.80 m (the "
            "nearest point of every brick is 0.90 m from the centre), every 24 deg, standing on "
            "end with a 0.115 m face towards the centre (P2 does not say how they stand; chosen "
            "upright so that they are seen as obstacles from everywhere inside). The robot's "
            "rotation axis at the centre."
        ),
    )


def all_scenes() -> dict[str, list[Scene]]:
    """Every shipped scene by group (sub-directory)."""
    return {
        "p1-train": training_scenes(),
        "p1-distance": distance_scenes(),
        "p1-deadend": deadend_scenes(),
        "p2-circle": [circle_scene()],
    }


def file_stem(scene: Scene) -> str:
    """The file name (without ``.yaml``) of a generated scene."""
    for prefix in ("p1-distance-", "p1-deadend-", "p1-"):
        if scene.name.startswith(prefix):
            return scene.name.removeprefix(prefix).replace(".", "_")
    return scene.name.removeprefix("p2-")


def main() -> None:
    """Validate and write every scene under this directory, removing stale files."""
    for group, scenes in all_scenes().items():
        d = HERE / group
        d.mkdir(exist_ok=True)
        wanted = set()
        for scene in scenes:
            validate_scene(scene, scene.name)
            path = d / f"{file_stem(scene)}.yaml"
            save_scene(scene, path)
            wanted.add(path.name)
        for stale in d.glob("*.yaml"):
            if stale.name not in wanted:
                stale.unlink()


if __name__ == "__main__":
    main()
