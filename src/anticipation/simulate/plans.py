"""Movement plans over the mental image: distance estimation and obstacle avoidance (P1 §4.1, §4.2).

A movement plan maps the current *predicted* retina image onto the next motor command or onto a
stop signal with a verdict (P1 §2, Fig. 2). The plan sees only the image, through the distances
from the robot's centre to the closest obstacle pixel in three 36° frontal sectors
(``anticipation.sensing.retina.frontal_sectors_batch``, robot's point of view: left, front,
right; the mirror reversal of the omnidirectional image is handled there). It never sees the
simulator's ground truth.

Two plans are implemented, both batched over many independent simulations (e.g. every setup of
an experiment at once, one anticipator per training-run combination):

* :class:`DistancePlan` (P1 §4.1): forward at 50 mm/s until, in the predicted image, an obstacle
  in the front sector comes within 7 px of the robot centre; the number of prediction steps is
  the judged distance (a time to contact in 2-s intervals).
* :class:`AvoidancePlan` (P1 §4.2): the hard-coded obstacle-avoidance rules; the simulation halts
  with ``"dead_end"`` when the front is blocked or with ``"passage"`` when the robot faces free
  space.

Thresholds are in retina pixels, as in the paper. Their physical meaning depends on the camera
and the retina's radial mapping (the r² law of P1 §3.2). For the simulated camera, the calibration
(``anticipation.sensing.calibration.threshold_meanings``, written to ``docs/calibration.json``
by ``python -m anticipation.sensing.calibration --out docs``) puts a brick touching the
robot's front at about 2 px from the robot centre, one 20 cm ahead at about 6.5 px and one
85 cm ahead at about 18.5 px, so P1's 6, 7, 8, 11 and 20 px mean roughly 17, 20, 26, 40 and
100 cm from the robot's front (the same metre values drive the ground-truth check of the
shipped dead-end scenes in ``world/scenes/_generate.py``). :func:`thresholds_in_metres` applies
any px -> m conversion to a plan's thresholds.

Typical use::

    plan = AvoidancePlan()
    result = plan.run(anticipator, images, sectors=retina_sectors())
    result.verdicts  # ["dead_end", "passage", ...]
    result.steps     # prediction steps per simulation
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch
from tqdm.auto import tqdm

from anticipation.device import device_of
from anticipation.errors import ConfigError

Sectors = Callable[[np.ndarray], np.ndarray]
"""A sector reader: images float32 ``(B, 40, 40)`` in [0, 1] -> distances ``(B, 3)`` in px
(left, front, right from the robot's point of view). A sector without an obstacle reports a
large value (``inf`` or the retina radius); every rule below treats it as "far"."""

CONTINUE, DEAD_END, PASSAGE, REACHED = 0, 1, 2, 3
"""Status codes returned by the batched rule functions (one per simulation)."""

VERDICTS = {DEAD_END: "dead_end", PASSAGE: "passage", REACHED: "reached"}
"""Status code -> verdict string (the scene files' ``label`` vocabulary for the first two)."""

LEFT, FRONT, RIGHT = 0, 1, 2
"""Column indices of a sector-distance array."""


class StepModel(Protocol):
    """What a plan needs from the rollout engine (``simulate.rollout.Anticipator``)."""

    def step(self, images: torch.Tensor, commands: torch.Tensor) -> torch.Tensor:
        """One prediction step: images ``[B, 40, 40]``, commands ``[B, 2]`` (mm/s) -> images."""


def retina_sectors(
    retina: Any = None, center: tuple[float, float] | None = None, threshold: float = 0.5
) -> Sectors:
    """The library's sector reader: ``sensing.retina.frontal_sectors_batch`` with fixed arguments.

    Args:
        retina: the ``sensing.retina.Retina`` whose images are read (its ``robot_center`` is the
            default centre); default a ``Retina()`` with the default camera.
        center: the robot's centre ``(row, col)`` in retina pixels; overrides the retina's.
        threshold: a pixel at or above this gray value counts as obstacle (0.5).

    Returns:
        A function images ``(B, 40, 40)`` -> float64 distances ``(B, 3)`` px (left, front,
        right, robot's point of view; an empty sector reports its farthest pixel, 21-28 px for
        the default retina, so "free" reads as >= 20 px).
    """
    from anticipation.sensing import retina as retina_mod

    if center is None:
        center = (retina if retina is not None else retina_mod.Retina()).robot_center
    centre = (float(center[0]), float(center[1]))

    def read(images: np.ndarray) -> np.ndarray:
        return np.asarray(
            retina_mod.frontal_sectors_batch(np.asarray(images), centre, threshold),
            dtype=np.float64,
        )

    return read


def _check_positive(owner: str, name: str, value: float) -> None:
    if not np.isfinite(value) or value <= 0:
        raise ConfigError(
            f"{owner}: parameter '{name}' must be a finite number > 0; got {value!r} instead."
        )


def _check_int(owner: str, name: str, value: int, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ConfigError(
            f"{owner}: parameter '{name}' must be an integer >= {low}; got {value!r} instead."
        )


@dataclass(frozen=True)
class StopConditions:
    """The two stop rules of P1 §4.2, shared by the avoidance plan and the recursive search.

    Dead end: the front sector is at most ``dead_end_front_px`` or all three sectors are at most
    ``dead_end_all_px``. Passage: all three sectors are at least ``passage_px``. Otherwise the
    simulation goes on. The two stops exclude each other because ``passage_px`` must exceed
    both dead-end thresholds (checked on construction).

    Attributes:
        dead_end_front_px: 6 px (P1 §4.2; about 17 cm ahead of the robot's front): an obstacle
            this close in front blocks the robot.
        dead_end_all_px: 8 px (P1 §4.2; about 26 cm): obstacles this close on all three sides.
        passage_px: 20 px (P1 §4.2; about 1 m): free space in every frontal sector.
    """

    dead_end_front_px: float = 6.0
    dead_end_all_px: float = 8.0
    passage_px: float = 20.0

    def __post_init__(self) -> None:
        for name in ("dead_end_front_px", "dead_end_all_px", "passage_px"):
            _check_positive("StopConditions", name, getattr(self, name))
        if self.passage_px <= max(self.dead_end_front_px, self.dead_end_all_px):
            raise ConfigError(
                "StopConditions: parameter 'passage_px' must exceed 'dead_end_front_px' and "
                f"'dead_end_all_px'; got passage_px={self.passage_px!r} with "
                f"dead_end_front_px={self.dead_end_front_px!r}, "
                f"dead_end_all_px={self.dead_end_all_px!r}."
            )

    def status(self, sectors: np.ndarray) -> np.ndarray:
        """Batched stop decision.

        Args:
            sectors: ``(B, 3)`` distances in px (left, front, right).

        Returns:
            ``(B,)`` int8: :data:`DEAD_END`, :data:`PASSAGE` or :data:`CONTINUE`.
        """
        s = _check_sectors(sectors)
        dead = (s[:, FRONT] <= self.dead_end_front_px) | np.all(s <= self.dead_end_all_px, axis=1)
        passage = np.all(s >= self.passage_px, axis=1) & ~dead
        out = np.full(len(s), CONTINUE, dtype=np.int8)
        out[dead] = DEAD_END
        out[passage] = PASSAGE
        return out


def _check_sectors(sectors: np.ndarray) -> np.ndarray:
    s = np.asarray(sectors, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 3:
        raise ConfigError(
            f"sector distances must have shape (B, 3) (left, front, right); got {s.shape}."
        )
    if np.isnan(s).any():
        raise ConfigError("sector distances contain NaN; the sector reader must return numbers.")
    return s


@dataclass
class PlanResult:
    """Outcome of a batch of simulated movements, one entry per starting image.

    Attributes:
        verdicts: ``(B,)`` ``"dead_end"``, ``"passage"`` (avoidance), ``"reached"`` (distance),
            or ``None`` where the step cap ended the simulation undecided.
        steps: ``(B,)`` int64, the number of prediction steps computed for each simulation
            (P1 counts these).
        sectors: per simulation, ``(T_b + 1, 3)`` the sector distances of every image seen.
        commands: per simulation, ``(T_b, 2)`` the commands issued (mm/s).
        images: per simulation, ``(T_b + 1, 40, 40)`` float32 the mental image sequence (the
            start image first), or ``None`` when the run was not asked to keep them.
    """

    verdicts: list[str | None]
    steps: np.ndarray
    sectors: list[np.ndarray]
    commands: list[np.ndarray]
    images: list[np.ndarray] | None = None

    @property
    def decided(self) -> np.ndarray:
        """``(B,)`` bool: the plan stopped by a rule rather than by the step cap."""
        return np.array([v is not None for v in self.verdicts], dtype=bool)


def _as_tensor(images: Any, device: torch.device | str = "cpu") -> torch.Tensor:
    """Images as a float32 tensor (B, H, W) on ``device`` (the CPU unless told otherwise)."""
    t = torch.as_tensor(np.asarray(images) if not isinstance(images, torch.Tensor) else images)
    t = t.detach().to(dtype=torch.float32, device=device)
    if t.ndim != 3:
        raise ConfigError(f"images must have shape (B, H, W); got {tuple(t.shape)}.")
    return t


def run_rule_plan(
    decide: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    anticipator: StepModel,
    images: Any,
    sectors: Sectors,
    max_steps: int,
    keep: bool = False,
    progress: bool | None = False,
) -> PlanResult:
    """Run a rule-based plan on a batch of start images until every simulation has stopped.

    At each step the sector distances of every still-running mental image are read, ``decide``
    maps them onto commands and stop codes, stopped simulations leave the batch, and the rest
    advance by one prediction step (forward model then denoiser) together. A simulation that has
    not stopped after ``max_steps`` prediction steps ends undecided (verdict ``None``).

    Args:
        decide: sectors ``(n, 3)`` -> ``(commands (n, 2) mm/s, status (n,))`` with the codes of
            this module.
        anticipator: the rollout engine; ``step(images [n, 40, 40], commands [n, 2])``.
        images: start images ``(B, 40, 40)`` (numpy or torch), values in [0, 1].
        sectors: the sector reader.
        max_steps: the step cap (prediction steps per simulation).
        keep: keep every mental image (for figures and GIFs).
        progress: show a tqdm bar over steps (``None``: only on a terminal).

    Returns:
        A :class:`PlanResult`.

    The mental images stay on the anticipator's device (:func:`anticipation.device.device_of`);
    each step copies the running batch to the host once, for the NumPy sector reader.
    """
    _check_int("run_rule_plan", "max_steps", max_steps, 0)
    dev = device_of(anticipator)
    current = _as_tensor(images, dev).clone()
    n = current.shape[0]
    verdicts: list[str | None] = [None] * n
    steps = np.zeros(n, dtype=np.int64)
    sec_hist: list[list[np.ndarray]] = [[] for _ in range(n)]
    cmd_hist: list[list[np.ndarray]] = [[] for _ in range(n)]
    img_hist: list[list[np.ndarray]] | None = [[] for _ in range(n)] if keep else None
    active = np.arange(n)
    bar = tqdm(total=max_steps, desc="mental simulation", unit="step", disable=progress is False)
    try:
        for t in range(max_steps + 1):
            if len(active) == 0:
                break
            whole = len(active) == n  # every simulation still runs: no gather, no scatter
            batch = current if whole else current[torch.from_numpy(active).to(dev)]
            batch_np = batch.cpu().numpy()
            sec = _check_sectors(sectors(batch_np))
            if len(sec) != len(active):
                raise ConfigError(
                    f"the sector reader returned {len(sec)} rows for {len(active)} images."
                )
            commands, status = decide(sec)
            for k, i in enumerate(active):
                sec_hist[i].append(sec[k])
                if img_hist is not None:
                    img_hist[i].append(batch_np[k].copy())
                if status[k] != CONTINUE:
                    verdicts[i] = VERDICTS[int(status[k])]
            go = status == CONTINUE
            if t == max_steps or not go.any():
                break
            moving = active[go]
            cmds = np.asarray(commands, dtype=np.float32)[go]
            for k, i in enumerate(moving):
                cmd_hist[i].append(cmds[k])
            cmds_t = torch.from_numpy(cmds).to(dev)
            if len(moving) == n:
                current = _as_tensor(anticipator.step(current, cmds_t), dev)
            else:
                mv = torch.from_numpy(moving).to(dev)
                current[mv] = _as_tensor(anticipator.step(current[mv], cmds_t), dev)
            steps[moving] += 1
            active = moving
            bar.update(1)
    finally:
        bar.close()
    return PlanResult(
        verdicts=verdicts,
        steps=steps,
        sectors=[np.array(h, dtype=np.float64).reshape(-1, 3) for h in sec_hist],
        commands=[np.array(h, dtype=np.float32).reshape(-1, 2) for h in cmd_hist],
        images=None if img_hist is None else [np.stack(h).astype(np.float32) for h in img_hist],
    )


@dataclass(frozen=True)
class DistancePlan:
    """Judge the distance to the obstacle in front by a simulated approach (P1 §4.1, Fig. 9).

    The robot moves straight at ``speed_mm_s`` in every prediction step until, in the predicted
    image, the front sector's distance is at most ``stop_px``. The number of prediction steps is
    the judgment: a time to contact in ``2 s`` intervals, i.e. a distance of
    ``steps * speed_mm_s * 2 s`` up to the constant offset of the stop threshold (P1 Fig. 10).

    Attributes:
        speed_mm_s: wheel speed of both sides, 50 mm/s (P1 §4.1).
        stop_px: 7 px from the robot centre (P1 §4.1, the circle segment of Fig. 9; about
            20 cm ahead of the robot's front for the simulated camera).
        max_steps: step cap; 60 steps of 10 cm are 6 m, beyond any test distance (85 cm).
    """

    speed_mm_s: float = 50.0
    stop_px: float = 7.0
    max_steps: int = 60

    def __post_init__(self) -> None:
        _check_positive("DistancePlan", "speed_mm_s", self.speed_mm_s)
        _check_positive("DistancePlan", "stop_px", self.stop_px)
        _check_int("DistancePlan", "max_steps", self.max_steps, 1)

    def decide(self, sectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Batched rule: sectors ``(B, 3)`` px -> commands ``(B, 2)`` mm/s, status ``(B,)``."""
        s = _check_sectors(sectors)
        status = np.where(s[:, FRONT] <= self.stop_px, REACHED, CONTINUE).astype(np.int8)
        commands = np.full((len(s), 2), self.speed_mm_s, dtype=np.float32)
        return commands, status

    def run(
        self,
        anticipator: StepModel,
        images: Any,
        sectors: Sectors,
        keep: bool = False,
        progress: bool | None = False,
    ) -> PlanResult:
        """Simulate the approach from each start image ``(B, 40, 40)``; see :func:`run_rule_plan`.

        ``result.steps[b]`` is the judged distance in prediction steps; ``result.verdicts[b]`` is
        ``"reached"``, or ``None`` if no obstacle came within ``stop_px`` in ``max_steps``.
        """
        return run_rule_plan(
            self.decide, anticipator, images, sectors, self.max_steps, keep, progress
        )


@dataclass(frozen=True)
class AvoidancePlan:
    """Recognise a dead end or a passage by simulated obstacle avoidance (P1 §4.2, Figs. 12–13).

    Rules, tested in this order on the sector distances (L, F, R) of the current mental image,
    from the robot's point of view (P1 words them on the mirror-reversed image, footnote 3: the
    paper's "left sector" is the robot's right side, so every turn goes *away* from the near
    obstacle):

    1. ``stop`` says dead end (F <= 6 px, or all <= 8 px): stop, ``"dead_end"``.
    2. R <= ``sharp_turn_px`` (7) and R < L: sharp left turn ``(-30, 30)``; mirrored: L <= 7 and
       L < R gives ``(30, -30)``.
    3. ``sharp_turn_px`` < R <= ``gentle_turn_px`` (8–11 px) and R < L: leftward ``(20, 50)``;
       mirrored ``(50, 20)``.
    4. ``stop`` says passage (all >= 20 px): stop, ``"passage"``.
    5. Otherwise forward at ``(60, 60)``.

    The paper states the bands on integers ("7 or less", "between 8 and 11"); for real-valued
    sector distances the gentle band is taken as ``(7, 11]`` so that no distance falls between
    rules (for integer distances this is exactly the paper's rule). A tie L == R matches neither
    turn ("smaller than" is strict) and the robot goes straight unless a stop rule applies.

    Attributes:
        stop: the dead-end and passage conditions (6, 8 and 20 px).
        sharp_turn_px: 7 px (P1 §4.2; about 20 cm from the robot's front).
        gentle_turn_px: 11 px (P1 §4.2; about 40 cm).
        sharp_turn_mm_s: ``(vL, vR)`` of the sharp turn away from an obstacle on the right,
            ``(-30, 30)``; the other side uses the swapped pair.
        gentle_turn_mm_s: ``(20, 50)`` (leftward); the other side ``(50, 20)``.
        forward_mm_s: 60 mm/s (P1 §4.2).
        max_steps: step cap per simulation; P1 needed 265 steps for all 16 setups together
            (about 17 per setup), so 200 is far above any completed run.
    """

    stop: StopConditions = field(default_factory=StopConditions)
    sharp_turn_px: float = 7.0
    gentle_turn_px: float = 11.0
    sharp_turn_mm_s: tuple[float, float] = (-30.0, 30.0)
    gentle_turn_mm_s: tuple[float, float] = (20.0, 50.0)
    forward_mm_s: float = 60.0
    max_steps: int = 200

    def __post_init__(self) -> None:
        _check_positive("AvoidancePlan", "sharp_turn_px", self.sharp_turn_px)
        _check_positive("AvoidancePlan", "gentle_turn_px", self.gentle_turn_px)
        _check_positive("AvoidancePlan", "forward_mm_s", self.forward_mm_s)
        _check_int("AvoidancePlan", "max_steps", self.max_steps, 1)
        if self.gentle_turn_px <= self.sharp_turn_px:
            raise ConfigError(
                "AvoidancePlan: parameter 'gentle_turn_px' must exceed 'sharp_turn_px'; got "
                f"{self.gentle_turn_px!r} <= {self.sharp_turn_px!r}."
            )
        for name in ("sharp_turn_mm_s", "gentle_turn_mm_s"):
            pair = getattr(self, name)
            if len(pair) != 2 or not pair[0] < pair[1]:
                raise ConfigError(
                    f"AvoidancePlan: parameter '{name}' must be a pair (vL, vR) with vL < vR (a "
                    f"turn to the left; the right turn is the swapped pair); got {pair!r}."
                )

    def decide(self, sectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Batched rules: sectors ``(B, 3)`` px -> commands ``(B, 2)`` mm/s, status ``(B,)``.

        Stopped rows get the command ``(0, 0)``; it is never executed.
        """
        s = _check_sectors(sectors)
        left, right = s[:, LEFT], s[:, RIGHT]
        status = self.stop.status(s)
        commands = np.full((len(s), 2), self.forward_mm_s, dtype=np.float32)
        sharp, gentle = np.asarray(self.sharp_turn_mm_s), np.asarray(self.gentle_turn_mm_s)
        right_near, left_near = right < left, left < right
        sharp_r = right_near & (right <= self.sharp_turn_px)
        sharp_l = left_near & (left <= self.sharp_turn_px)
        gentle_r = right_near & (right > self.sharp_turn_px) & (right <= self.gentle_turn_px)
        gentle_l = left_near & (left > self.sharp_turn_px) & (left <= self.gentle_turn_px)
        commands[gentle_r] = gentle
        commands[gentle_l] = gentle[::-1]
        commands[sharp_r] = sharp
        commands[sharp_l] = sharp[::-1]
        commands[status != CONTINUE] = 0.0
        return commands, status

    def run(
        self,
        anticipator: StepModel,
        images: Any,
        sectors: Sectors,
        keep: bool = False,
        progress: bool | None = False,
    ) -> PlanResult:
        """Simulate obstacle avoidance from each start image ``(B, 40, 40)``.

        See :func:`run_rule_plan`; ``result.verdicts`` holds ``"dead_end"``, ``"passage"`` or
        ``None`` (the step cap was reached; an experiment scores it as an error).
        """
        return run_rule_plan(
            self.decide, anticipator, images, sectors, self.max_steps, keep, progress
        )


def thresholds_in_metres(plan: DistancePlan | AvoidancePlan, px_to_m: Callable[[float], float]):
    """The plan's pixel thresholds with their floor distances from the robot's rotation axis.

    Args:
        plan: a plan.
        px_to_m: retina radius (px) -> floor distance (m), e.g. from
            ``anticipation.sensing.calibration``.

    Returns:
        ``{name: (px, metres)}`` for every threshold of the plan.
    """
    if isinstance(plan, DistancePlan):
        names = {"stop_px": plan.stop_px}
    else:
        names = {
            "dead_end_front_px": plan.stop.dead_end_front_px,
            "dead_end_all_px": plan.stop.dead_end_all_px,
            "sharp_turn_px": plan.sharp_turn_px,
            "gentle_turn_px": plan.gentle_turn_px,
            "passage_px": plan.stop.passage_px,
        }
    return {k: (float(v), float(px_to_m(v))) for k, v in names.items()}
