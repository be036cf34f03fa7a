"""P3 Fig. 4's interaction: a cup that jumps between positions, shared by Figs. 4-6.

Cached stages ``p3-tracking`` (the protocol's jumps) and ``p3-untaught`` (jumps of sizes never
taught nor used by the protocol).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from anticipation._seeding import resolve_rng
from anticipation.experiments.base import RunContext
from anticipation.experiments.p3._head import run_episode
from anticipation.experiments.p3._models import P3Config, config_of, models
from anticipation.simulate.tracking import P3Models
from anticipation.world.head import DT_S, CupMotion, random_cup_position

JUMP_DEG = (8.0, 28.0)
"""Jump sizes of the Fig. 4 protocol (degrees): at least 8° in azimuth or elevation, at most
28° in azimuth (and 20° in elevation)."""
UNTAUGHT_JUMP_DEG = (28.0, 30.0)
"""Azimuth jumps never used by the protocol (nor taught: a basic sequence turns the head by
8°): 28–30° seen from the neck, just inside half the 60.9° field of view (30.45°)."""
JUMP_S = 0.25
"""Duration of a jump (s): 2 samples at 7 Hz."""


def jump_targets(
    rng: np.random.Generator, n: int, azimuth_deg: tuple[float, float] | None = None
) -> np.ndarray:
    """``n + 1`` cup positions, successive ones a jump apart.

    Args:
        rng: the random generator.
        n: number of jumps.
        azimuth_deg: ``None`` (default): the protocol's jumps, 8–28° apart in azimuth or
            elevation (:data:`JUMP_DEG`); ``(lo, hi)``: jumps of ``lo``–``hi`` degrees in
            azimuth (at most 20° in elevation), e.g. :data:`UNTAUGHT_JUMP_DEG`.
    """
    pts = [random_cup_position(rng, yaw_deg=20.0, pitch_deg=(-10.0, 15.0))]
    while len(pts) < n + 1:
        q = random_cup_position(rng, yaw_deg=20.0, pitch_deg=(-10.0, 15.0))
        d = np.abs(_angles(q) - _angles(pts[-1]))
        if azimuth_deg is None:
            ok = d.max() >= JUMP_DEG[0] and d[0] <= JUMP_DEG[1] and d[1] <= 20.0
        else:
            ok = azimuth_deg[0] <= d[0] <= azimuth_deg[1] and d[1] <= 20.0
        if ok:
            pts.append(q)
    return np.array(pts)


def _angles(p: np.ndarray) -> np.ndarray:
    """Azimuth and elevation (deg) of a point seen from the neck."""
    return np.degrees([math.atan2(p[1], p[0]), math.atan2(p[2], math.hypot(p[0], p[1]))])


def jump_trial(args: tuple) -> dict[str, Any]:
    """One Fig. 4 trial (module-level so that ``ctx.map`` can send it to workers).

    Args:
        args: ``(models_dir, seed, n_jumps, hold_steps, trial_index)``, optionally followed by
            the azimuth range of the jumps (see :func:`jump_targets`; default the protocol's).

    Returns:
        The episode log (lists) plus ``residuals``: the observed visual error at the last
        sample before each next jump (after the saccade), one per jump (NaN when not seen).
    """
    mdir, seed, n_jumps, hold, _ = args[:5]
    azimuth = args[5] if len(args) > 5 else None
    m = P3Models.load(mdir)
    rng = resolve_rng(seed)
    targets = jump_targets(rng, n_jumps, azimuth)
    motion = CupMotion.jumps(targets, hold_s=hold * DT_S, jump_s=JUMP_S)
    n_steps = int(math.floor(motion.duration / DT_S))
    log = run_episode(m, motion, n_steps, seed=int(rng.integers(2**31)))
    t = np.arange(n_steps) * DT_S
    residuals, jump_steps = [], []
    for j in range(1, n_jumps + 1):
        start = j * hold * DT_S + (j - 1) * JUMP_S  # this jump starts
        end = start + JUMP_S + hold * DT_S  # the next jump starts (or the episode ends)
        k_start = int(np.searchsorted(t, start))
        k_end = int(np.searchsorted(t, end - 1e-9)) - 1
        jump_steps.append(k_start)
        residuals.append(float(log["e_obs"][min(k_end, n_steps - 1)]))
    return {k: v.tolist() for k, v in log.items()} | {
        "residuals": residuals,
        "jump_steps": jump_steps,
    }


def _trial_args(m: P3Models, cfg: P3Config, seed: int, *extra: Any) -> list[tuple]:
    rng = resolve_rng(seed)
    seeds = [int(s) for s in rng.integers(0, 2**31, size=cfg.jump_trials)]
    return [
        (m.directory, s, cfg.jumps_per_trial, cfg.hold_steps, i, *extra)
        for i, s in enumerate(seeds)
    ]


def tracking_runs(ctx: RunContext, cfg: P3Config | None = None) -> list[dict[str, Any]]:
    """The Fig. 4 trials (cached stage ``p3-tracking``), shared by Figs. 4, 5 and 6."""
    cfg = config_of(ctx, cfg)
    m = models(ctx, cfg)
    params = {
        "models": m.directory.name,
        "trials": cfg.jump_trials,
        "jumps": cfg.jumps_per_trial,
        "hold": cfg.hold_steps,
    }

    def build(tmp: Path) -> None:
        runs = ctx.map(jump_trial, _trial_args(m, cfg, ctx.seed + 4))
        (tmp / "runs.json").write_text(json.dumps(runs), "utf-8")

    path = ctx.artifact("p3-tracking", params, build)
    runs = json.loads((path / "runs.json").read_text("utf-8"))
    for r in runs:
        for k, v in r.items():
            r[k] = np.asarray(v, dtype=float)
    return runs


def untaught_jump_runs(ctx: RunContext, cfg: P3Config | None = None) -> list[dict[str, Any]]:
    """Fig. 4 trials with jumps of :data:`UNTAUGHT_JUMP_DEG` (cached stage ``p3-untaught``).

    As many trials and jumps as :func:`tracking_runs`, with other seeds; only the residuals
    and the jump steps are kept.
    """
    cfg = config_of(ctx, cfg)
    m = models(ctx, cfg)
    params = {
        "models": m.directory.name,
        "trials": cfg.jump_trials,
        "jumps": cfg.jumps_per_trial,
        "hold": cfg.hold_steps,
        "azimuth_deg": UNTAUGHT_JUMP_DEG,
    }

    def build(tmp: Path) -> None:
        args = _trial_args(m, cfg, ctx.seed + 40, UNTAUGHT_JUMP_DEG)
        runs = [
            {"residuals": r["residuals"], "jump_steps": r["jump_steps"]}
            for r in ctx.map(jump_trial, args)
        ]
        (tmp / "runs.json").write_text(json.dumps(runs), "utf-8")

    path = ctx.artifact("p3-untaught", params, build)
    return json.loads((path / "runs.json").read_text("utf-8"))
