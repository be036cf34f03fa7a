"""Planners of the act layer: from one observation to a simulated plan (never ground truth).

A planner maps the robot's current observation onto a :class:`Decision`: the commands of a
mental simulation that starts from that observation, the simulation's verdict and what it
imagined. The loop (``act.loop``) executes the first K commands and asks again.

* :class:`AvoidancePlanner` (P1 §4.2, §5): a movement plan (:class:`~anticipation.simulate.plans.
  AvoidancePlan`, P1's three-sector rules, or :class:`~anticipation.act.learned.
  LearnedAvoidancePlan`, the mapping the robot learned from its bumpers) run on the learned
  anticipator from the current retina image, for at most ``horizon`` prediction steps.
* :class:`GoalPlanner` (P2 §2.6, §3.2): :func:`~anticipation.simulate.goal.plan_goal` on the
  sector chain from the current sector vector; "reached" once the observed goal sector is
  within the tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from anticipation.errors import ConfigError


@dataclass
class Decision:
    """What a planner decided from one observation.

    Attributes:
        commands: ``(T, 2)`` mm/s, the simulated plan (executed from the first).
        verdict: ``"dead_end"`` / ``"passage"`` / ``None`` (avoidance: undecided within the
            horizon); ``"reached"`` / ``"found"`` / ``"not_found"`` (goal).
        mental: the imagined observations, ``(T + 1, ...)``, the start first.
        readings: what the plan read from each imagined observation (avoidance: ``(T + 1, 3)``
            sector distances or learned risks; goal: the goal sector's predicted px).
        steps: prediction steps the simulation computed.
    """

    commands: np.ndarray
    verdict: str | None
    mental: np.ndarray
    readings: np.ndarray
    steps: int


class AvoidancePlanner:
    """Simulate an avoidance plan from the current retina image on the learned anticipator.

    Args:
        anticipator: ``simulate.rollout.Anticipator`` (forward model then denoiser).
        plan: an object with ``run(anticipator, images, sectors, keep)`` and ``max_steps``
            (``AvoidancePlan()`` or ``LearnedAvoidancePlan``).
        reader: what the plan reads from mental images ``(B, 40, 40) -> (B, 3)`` (the sector
            reader ``simulate.plans.retina_sectors`` for the rules, the learned plan's own
            ``reader`` for the learned one).
        horizon: prediction steps per re-planning cycle at most (the plan's step cap).
    """

    def __init__(self, anticipator: Any, plan: Any, reader: Any, horizon: int = 40) -> None:
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ConfigError(f"AvoidancePlanner: horizon must be an integer >= 1; got {horizon!r}")
        self.anticipator = anticipator
        self.plan = replace(plan, max_steps=horizon)
        self.reader = reader
        self.horizon = horizon

    @property
    def forward_mm_s(self) -> tuple[float, float]:
        """The plan's command in free space (executed when it says "passage" at once)."""
        v = float(getattr(self.plan, "forward_mm_s", 60.0))
        return (v, v)

    def plan_from(self, image: np.ndarray) -> Decision:
        """Run the plan from ``image`` ``(40, 40)``; see :class:`Decision`."""
        res = self.plan.run(
            self.anticipator, np.asarray(image, np.float32)[None], self.reader, keep=True
        )
        return Decision(
            commands=np.asarray(res.commands[0], dtype=np.float64).reshape(-1, 2),
            verdict=res.verdicts[0],
            mental=res.images[0],
            readings=np.asarray(res.sectors[0]),
            steps=int(res.steps[0]),
        )


class GoalPlanner:
    """Plan P2's goal-directed movement from the current sector vector (P2 §2.6).

    Args:
        model: a fitted ``SectorForwardModel`` (or a ``Chain``).
        optimizer: ``simulate.goal`` optimiser (``FastAnnealing``, ``Powell``, ``CrossEntropy``).
        sector: goal sector k (0..9).
        target: goal value t_k (px).
        max_links: longest chain tried per plan.
        tolerance_px: the goal counts as reached in an observation within this (P2: 0.5 px).
        min_distance_px: the proximity penalty's thresholds (``plan_goal``), e.g. the
            exploration's too-close distances.
        seed: int or generator for the stochastic optimisers.
    """

    def __init__(
        self,
        model: Any,
        optimizer: Any,
        sector: int,
        target: float,
        *,
        max_links: int = 6,
        tolerance_px: float = 0.5,
        min_distance_px: Any = "auto",
        seed: Any = None,
    ) -> None:
        from anticipation._seeding import resolve_rng

        if not (isinstance(sector, int) and 0 <= sector <= 9):
            raise ConfigError(f"GoalPlanner: sector must be an integer 0..9; got {sector!r}")
        self.model, self.optimizer = model, optimizer
        self.sector, self.target = sector, float(target)
        self.max_links, self.tolerance_px = max_links, float(tolerance_px)
        self.min_distance_px = min_distance_px
        self.rng = resolve_rng(seed)

    def reached(self, observation: np.ndarray) -> bool:
        """Whether the observed goal sector is within the tolerance of the target."""
        return abs(float(observation[self.sector]) - self.target) <= self.tolerance_px

    def plan_from(self, observation: np.ndarray) -> Decision:
        """Plan from the sector vector ``observation`` ``(10,)`` px."""
        from anticipation.simulate.goal import plan_goal

        obs = np.asarray(observation, dtype=np.float64)
        if self.reached(obs):
            return Decision(np.zeros((0, 2)), "reached", obs[None], obs[None, self.sector], 0)
        p = plan_goal(
            self.model,
            obs,
            self.sector,
            self.target,
            self.optimizer,
            seed=self.rng,
            max_links=self.max_links,
            min_distance_px=self.min_distance_px,
        )
        return Decision(
            commands=np.asarray(p.commands, dtype=np.float64).reshape(-1, 2),
            verdict="found" if p.found else "not_found",
            mental=np.asarray(p.predicted),
            readings=np.asarray(p.predicted)[:, self.sector],
            steps=int(p.n_links),
        )
