"""The receding-horizon loop: observe, simulate the plan mentally, execute K commands, repeat.

P1 §5: "the robot may execute only the first few steps of a simulation, take a new picture, run
the simulation again, and so forth." :func:`drive` does exactly that through the
:class:`~anticipation.act.robot.Robot` interface, with ``replan_every = K`` commands per cycle
(``None`` = open loop: one plan from the first picture, executed to its end). It sees only
camera images and the bumpers. The episode ends when

* the planner says ``"dead_end"`` (the robot stops in front: P1's dead end recognised),
  or ``"reached"`` (P2's goal seen in the observation);
* a bumper is pressed (a collision: the robot stops);
* ``max_steps`` commands were executed, or ``terminated()`` says so: the world's verdict
  ("out the far side"), as a Gymnasium env's ``terminated``; it never reaches the planner.

With ``record=True`` every executed command keeps the true camera view beside the mental
image (and its readings) that chose it, for the GIF of ``act.outputs``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from anticipation.errors import ConfigError


@dataclass
class Episode:
    """What one closed-loop run did (robot-side; the scorer adds the ground truth).

    Attributes:
        outcome: ``"stopped"`` (dead end recognised), ``"reached"`` (goal seen), ``"bumped"``,
            ``"terminated"`` (the world ended it), ``"ended"`` (the plan had nothing more to
            execute: open loop without ``free_command``) or ``"max_steps"``.
        commands: ``(S, 2)`` executed commands, mm/s.
        cycles: one dict per re-planning cycle: ``step`` (commands executed before it),
            ``verdict``, ``planned`` (commands simulated), ``executed``, ``plan_s`` (wall time).
        frames: with ``record``: per executed command ``(camera rgb, mental image, readings)``;
            the last entry shows the final view.
        bumps: intervals with a pressed bumper.
    """

    outcome: str = "max_steps"
    commands: list[tuple[float, float]] = field(default_factory=list)
    cycles: list[dict[str, Any]] = field(default_factory=list)
    frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)
    bumps: int = 0

    @property
    def steps(self) -> int:
        """Commands executed."""
        return len(self.commands)


def drive(
    robot: Any,
    perceive: Callable[[np.ndarray], np.ndarray],
    planner: Any,
    *,
    replan_every: int | None = 1,
    max_steps: int = 40,
    free_command: tuple[float, float] | None = None,
    terminated: Callable[[], bool] | None = None,
    record: bool = False,
) -> Episode:
    """Run the loop (module docstring).

    Args:
        robot: ``observe()`` and ``step(vl, vr)`` (:class:`~anticipation.act.robot.Robot`).
        perceive: camera image -> what the planner reads (the retina image, the sector vector).
        planner: ``plan_from(observation) -> Decision`` (``act.planners``).
        replan_every: K, commands executed per cycle; ``None``: open loop (K = infinity).
        max_steps: commands executed at most.
        free_command: executed when a plan has no commands but no stop either (P1's
            "passage" seen at once: keep driving forward); ``None`` ends the episode there.
        terminated: the world's end of the episode (checked after every command).
        record: keep the frames for the GIF.
    """
    if replan_every is not None and not (isinstance(replan_every, int) and replan_every >= 1):
        raise ConfigError(
            f"drive: replan_every must be an integer >= 1 or None; got {replan_every!r}"
        )
    if not (isinstance(max_steps, int) and max_steps >= 0):
        raise ConfigError(f"drive: max_steps must be an integer >= 0; got {max_steps!r}")
    ep = Episode()
    done = terminated or (lambda: False)
    rgb = robot.observe()
    decision = None
    while ep.steps < max_steps and not done():
        if decision is not None and replan_every is None:  # open loop: blind from here on
            if free_command is None:
                ep.outcome = "ended"
                break
            queue, shown = [free_command], None
        else:
            start = time.perf_counter()
            decision = shown = planner.plan_from(perceive(rgb))
            cycle = {
                "step": ep.steps,
                "verdict": decision.verdict,
                "planned": len(decision.commands),
                "prediction_steps": decision.steps,
                "plan_s": time.perf_counter() - start,
            }
            ep.cycles.append(cycle)
            if decision.verdict in ("dead_end", "reached"):
                ep.outcome = "stopped" if decision.verdict == "dead_end" else "reached"
                break
            cmds = decision.commands if replan_every is None else decision.commands[:replan_every]
            queue = [(float(c[0]), float(c[1])) for c in cmds]
            if not queue and free_command is not None:
                queue = [free_command]
            if not queue:
                ep.outcome = "ended"
                break
            cycle["executed"] = len(queue)
        for j, (vl, vr) in enumerate(queue):
            if record:
                k = None if shown is None else min(j, len(shown.mental) - 1)
                ep.frames.append(
                    (rgb, None, None) if k is None else (rgb, shown.mental[k], shown.readings[k])
                )
            feedback = robot.step(vl, vr)
            ep.commands.append((vl, vr))
            rgb = robot.observe()
            if feedback.bumped:
                ep.bumps += 1
                ep.outcome = "bumped"
                break
            if ep.steps >= max_steps or done():
                break
        if ep.outcome == "bumped":
            break
    if ep.outcome == "max_steps" and done():
        ep.outcome = "terminated"
    if record:
        ep.frames.append((rgb, None, None))
    return ep


def explore(
    robot: Any,
    perceive: Callable,
    rng: np.random.Generator,
    max_steps: int = 40,
    hold: int = 5,
    keep_camera: bool = False,
) -> dict[str, Any]:
    """P1 §3.1's random exploration through the robot interface, with the bumpers recorded.

    Each sequence holds a velocity pair of P1's set for up to ``hold`` intervals; a bump ends
    it. Returns ``{"images" (S + 1, ...), "commands" (S, 2), "bumped" (S,)}`` (the tactile
    experience P1 §5 proposes to learn from), plus ``"camera"`` (the S + 1 camera images) with
    ``keep_camera``.
    """
    from anticipation.explore.rules import p1_velocity_set

    vset = np.asarray(p1_velocity_set(), dtype=np.float64)
    camera = [robot.observe()]
    images, commands, bumped = [perceive(camera[0])], [], []
    while len(commands) < max_steps:
        v = vset[rng.integers(len(vset))]
        for _ in range(hold):
            fb = robot.step(float(v[0]), float(v[1]))
            camera.append(robot.observe())
            images.append(perceive(camera[-1]))
            commands.append(v)
            bumped.append(fb.bumped)
            if fb.bumped or len(commands) >= max_steps:
                break
    out: dict[str, Any] = {
        "images": np.stack(images),
        "commands": np.asarray(commands, dtype=np.float32).reshape(-1, 2),
        "bumped": np.asarray(bumped, dtype=bool),
    }
    if keep_camera:
        out["camera"] = camera
    return out
