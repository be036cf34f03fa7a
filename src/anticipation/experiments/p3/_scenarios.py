"""P3 Fig. 7's occlusion and Fig. 8's switching trials (executor tasks, one per trial)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from anticipation._seeding import resolve_rng
from anticipation.experiments.p3._head import run_episode
from anticipation.simulate.tracking import P3Models
from anticipation.world.head import DT_S, CupMotion, normalise_joints, random_cup_position


def occlusion_setup(rng: np.random.Generator) -> tuple[CupMotion, Any, int]:
    """A cup that moves sideways at constant speed behind a sheet of paper.

    The cup (0.6–0.7 m ahead, at a random height) rests 1.5 s, then crosses from one side to
    the other at 0.07–0.11 m/s; a 0.12 m wide sheet stands 0.35 m ahead, in the middle of the
    path's line of sight, hiding the cup for about a second.

    Returns:
        ``(motion, sheet, n_steps)``.
    """
    from anticipation.world.head import Sheet

    x = rng.uniform(0.6, 0.7)
    z = rng.uniform(0.02, 0.10)
    sign = rng.choice([-1.0, 1.0])
    y0, y1 = sign * 0.22, -sign * 0.22
    speed = rng.uniform(0.07, 0.11)
    duration = abs(y1 - y0) / speed
    rest = 1.5
    motion = CupMotion.linear(np.array([x, y0, z]), np.array([x, y1, z]), duration, t0=rest)
    ys = rng.uniform(-0.02, 0.02)
    sheet = Sheet(center=(0.35, ys, z), width=0.12, height=0.297)
    n_steps = int((rest + duration + 1.5) / DT_S)
    return motion, sheet, n_steps


OCCLUSION_MODES = {
    "predict": ("predict", True),
    "literal": ("predict", False),
    "hold": ("hold", True),
    "velocity": ("velocity", True),
    "stop": ("stop", True),
}
"""Runs of each Fig. 7 crossing: name -> (:class:`FeatureSource` mode, self-motion
compensation)."""


def occlusion_trial(args: tuple[Path, int]) -> dict[str, Any]:
    """One Fig. 7 trial: the same crossing with P3's predicted feature and with the baselines.

    Five runs of the same crossing (:data:`OCCLUSION_MODES`): ``predict`` (predicted feature
    with self-motion compensation), ``literal`` (predicted feature without compensation), the
    rule baselines ``hold`` (last observation held) and ``velocity`` (constant-velocity
    extrapolation), both compensated like ``predict``, and ``stop`` (the head stops while the
    cup is lost).

    Returns:
        The logs and, for each, the observed visual error at the
        first sample where the cup is seen again after the longest loss (``reappear_error``),
        the loss's first step and length.
    """
    mdir, seed = args
    m = P3Models.load(mdir)
    rng = resolve_rng(seed)
    motion, sheet, n_steps = occlusion_setup(rng)
    world_seed = int(rng.integers(2**31))
    start_v = motion.position(0.0)
    # start looking at the cup (the robot has been tracking it): aim the head at it
    start = normalise_joints(np.array([math.atan2(start_v[1], start_v[0]), 0.0]))
    out: dict[str, Any] = {}
    for mode, (source_mode, compensate) in OCCLUSION_MODES.items():
        log = run_episode(
            m,
            motion,
            n_steps,
            seed=world_seed,
            sheet=sheet,
            mode=source_mode,
            start_joints=start,
            compensate=compensate,
        )
        seen = np.all(log["v_obs"] >= 0, axis=1)
        first, length = longest_loss(seen)
        k = first + length
        err = float(log["e_obs"][k]) if length > 0 and k < n_steps else float("nan")
        out[mode] = {kk: v.tolist() for kk, v in log.items()}
        out[mode] |= {"reappear_error": err, "loss_start": first, "loss_length": length}
    return out


def longest_loss(seen: np.ndarray) -> tuple[int, int]:
    """Start and length of the longest run of ``False`` in ``seen`` after the first sighting.

    Example:
        >>> longest_loss(np.array([False, True, False, False, True, False]))
        (2, 2)
    """
    best = (0, 0)
    k = int(np.argmax(seen)) if seen.any() else len(seen)
    while k < len(seen):
        if not seen[k]:
            j = k
            while j < len(seen) and not seen[j]:
                j += 1
            if j - k > best[1]:
                best = (k, j - k)
            k = j
        else:
            k += 1
    return best


SWITCH_STEPS = (34, 47, 80)
"""P3 Fig. 8: a_s = +1 from step 34, back to -1 at step 47; the episode ends at 80."""


def switch_trial(args: tuple[Path, int]) -> dict[str, Any]:
    """One Fig. 8 trial: tracking, evasion from step 34, tracking again from step 47.

    The cup is held by a hand: it starts off-centre (a visual error to compensate) and then
    drifts slowly (a few cm/s) along a smooth random path, as a hand-held cup does.

    Returns:
        The log, and ``e_switch`` (true visual error at step 34), ``e_back`` (at step 47),
        ``e_peak`` (largest true error in 34..47), ``e_end`` (at the last step).
    """
    mdir, seed = args
    m = P3Models.load(mdir)
    rng = resolve_rng(seed)
    on, off, n = SWITCH_STEPS
    p0 = random_cup_position(rng, yaw_deg=18.0, pitch_deg=(-8.0, 12.0))
    times, pts = [0.0], [p0]
    t = 0.0
    while t < n * DT_S:
        t += rng.uniform(1.0, 2.0)
        step = rng.normal(0.0, 0.04, size=3) * np.array([0.5, 1.0, 1.0])
        pts.append(pts[-1] + step)
        times.append(t)
    motion = CupMotion(np.array(times), np.array(pts))
    schedule = [(-1.0 if (k < on or k >= off) else 1.0) for k in range(n)]
    log = run_episode(m, motion, n, seed=int(rng.integers(2**31)), a_s_schedule=schedule)
    e = log["e_true"]
    res = {k: v.tolist() for k, v in log.items()}
    return res | {
        "e_switch": float(e[on]),
        "e_back": float(e[off]),
        "e_peak": float(np.max(e[on : off + 1])),
        "e_end": float(e[-1]),
    }
