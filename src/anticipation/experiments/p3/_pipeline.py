"""Shared stages of P3's experiments: recordings, the two CTRNNs, and closed-loop episodes.

Stages (cached with :meth:`RunContext.artifact`):

* ``p3-models``: record the five basic self-motion sequences and the cup-motion sequences in
  the head world, train the self-motion predictor (4 I/O + 10 context units) and the visual
  feature predictor (2 I/O + 10 context units); saves both recordings (HDF5) and both model
  directories.
* ``p3-tracking``: the Fig. 4 interaction (cup jumping between positions), shared by Figs. 4–6.

:func:`run_episode` is the robot's control loop: each 7 Hz cycle it reads the camera image and
the joints from :class:`~anticipation.world.head_env.NaoHeadEnv`, extracts ``v_f`` (largest
green blob), gets the observed or predicted feature from :class:`FeatureSource`, runs
Algorithm 1 and sends ``p_out``. The env's ``info`` (ground truth) is only logged, for
evaluation.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anticipation._seeding import resolve_rng
from anticipation.errors import ConfigError
from anticipation.experiments.base import RunContext
from anticipation.explore.head_recording import (
    load_recording,
    record_object_motion,
    record_self_motion,
    save_recording,
)
from anticipation.models.ctrnn import CTRNN
from anticipation.sensing.blob import is_seen, largest_blob_center
from anticipation.simulate.selector import V_GOAL, FeatureSource, PredictiveActionSelector
from anticipation.world.head import DT_S, CupMotion, random_cup_position
from anticipation.world.head_env import NaoHeadEnv

SIZES: dict[str, dict[str, Any]] = {
    "tiny": {
        "sm_samples": 8,
        "sm_epochs": 1500,
        "obj_sequences": 10,
        "obj_epochs": 120,
        "jump_trials": 1,
        "jumps_per_trial": 3,
        "hold_steps": 24,
        "occlusion_trials": 2,
        "switch_trials": 2,
    },
    "quick": {
        "sm_samples": 8,
        "sm_epochs": 3000,
        "obj_sequences": 46,
        "obj_epochs": 800,
        "jump_trials": 4,
        "jumps_per_trial": 6,
        "hold_steps": 28,
        "occlusion_trials": 10,
        "switch_trials": 6,
    },
    "paper": {
        "sm_samples": 8,
        "sm_epochs": 6000,
        "obj_sequences": 46,
        "obj_epochs": 3000,
        "jump_trials": 6,
        "jumps_per_trial": 6,
        "hold_steps": 28,
        "occlusion_trials": 20,
        "switch_trials": 10,
    },
}
"""Sizes per scale. ``paper``: 46 cup sequences (P3 §II-C.2), >= 20 jumps (the issue)."""

SM_STEP_DEG = (1.0, 0.8)
"""Joint change per sample of the basic sequences (yaw, pitch), degrees: a slow motion."""
FEATURE_WINDOW = 8
"""Samples the feature predictor recognises when the cup is lost."""


def sizes(scale: str) -> dict[str, Any]:
    """The sizes of ``scale`` (one of tiny, quick, paper)."""
    if scale not in SIZES:
        raise ConfigError(f"P3 pipeline: scale {scale!r} unknown; allowed {sorted(SIZES)}")
    return dict(SIZES[scale])


@dataclass
class P3Models:
    """The trained predictors and where they came from."""

    self_motion: CTRNN
    feature: CTRNN
    directory: Path


def _build_models(tmp: Path, sz: dict[str, Any], seed: int) -> None:
    rng = resolve_rng(seed)
    sm = record_self_motion(n_samples=sz["sm_samples"], step_deg=SM_STEP_DEG, seed=rng)
    obj = record_object_motion(n_sequences=sz["obj_sequences"], seed=rng)
    save_recording(sm, tmp / "self_motion.h5")
    save_recording(obj, tmp / "object.h5")
    net_sm = CTRNN(n_epochs=sz["sm_epochs"], closed_loop=1.0, seed=rng, progress=False)
    net_sm.fit(sm.sequences).save(tmp / "self_motion")
    net_f = CTRNN(
        n_epochs=sz["obj_epochs"], closed_loop=0.0, learning_rate=0.01, seed=rng, progress=False
    )
    net_f.fit(obj.sequences).save(tmp / "feature")
    (tmp / "training.json").write_text(
        json.dumps(
            {
                "self_motion_final_mse": net_sm.final_loss_,
                "feature_final_mse": net_f.final_loss_,
                "self_motion_names": sm.names,
            }
        ),
        "utf-8",
    )


def models(ctx: RunContext) -> P3Models:
    """Record and train (cached) the two predictors of ``ctx.scale``."""
    sz = sizes(ctx.scale)
    keys = ("sm_samples", "sm_epochs", "obj_sequences", "obj_epochs")
    params = {k: sz[k] for k in keys} | {"sm_step_deg": SM_STEP_DEG}
    path = ctx.artifact("p3-models", params, lambda tmp: _build_models(tmp, sz, ctx.seed))
    return P3Models(CTRNN.load(path / "self_motion"), CTRNN.load(path / "feature"), path)


def training_summary(m: P3Models) -> dict[str, Any]:
    """Final training MSEs and the recordings' sizes."""
    info = json.loads((m.directory / "training.json").read_text("utf-8"))
    sm = load_recording(m.directory / "self_motion.h5", "self-motion")
    obj = load_recording(m.directory / "object.h5", "object")
    info["n_self_motion_sequences"] = len(sm.sequences)
    info["self_motion_lengths"] = [len(s) for s in sm.sequences]
    info["n_object_sequences"] = len(obj.sequences)
    info["object_lengths_range"] = [min(map(len, obj.sequences)), max(map(len, obj.sequences))]
    return info


def run_episode(
    m: P3Models,
    motion: CupMotion,
    n_steps: int,
    seed: int,
    sheet=None,
    mode: str = "predict",
    a_s_schedule: list[float] | None = None,
    start_joints: np.ndarray | None = None,
    compensate: bool = True,
) -> dict[str, np.ndarray]:
    """Run the predictive action selector in closed loop with the head world.

    Args:
        m: the trained predictors.
        motion: the cup's trajectory.
        n_steps: number of 7 Hz cycles.
        seed: seed of the world's noise.
        sheet: an occluding :class:`~anticipation.world.head.Sheet` or ``None``.
        mode: ``"predict"`` (P3: the predicted feature while the cup is lost), or a baseline
            (:class:`FeatureSource`): ``"stop"`` (the head stops while the cup is lost),
            ``"hold"`` (the last observation held), ``"velocity"`` (constant-velocity
            extrapolation).
        a_s_schedule: ``a_s`` per cycle (default -1 throughout: tracking).
        start_joints: normalised start joints (default home).
        compensate: self-motion compensation of the predicted feature (:class:`FeatureSource`).

    Returns:
        Arrays over cycles: ``v_obs`` (T, 2) with (-1, -1) where not seen, ``v_used`` (T, 2)
        (NaN where the head stopped), ``predicted`` (T,) bool, ``c_opt`` (T,) (-1: stopped),
        ``joints`` (T, 2) normalised readings, ``command`` (T, 2), ``a_s`` (T,), and ground truth
        for evaluation: ``v_true`` (T, 2), ``e_obs`` (T,) (NaN where not seen), ``e_true`` (T,).
    """
    env = NaoHeadEnv(max_steps=n_steps)
    options = {"motion": motion, "sheet": sheet}
    if start_joints is not None:
        options["joints"] = start_joints
    obs, info = env.reset(seed=seed, options=options)
    selector = PredictiveActionSelector(m.self_motion)
    source = FeatureSource(m.feature, window=FEATURE_WINDOW, mode=mode, compensate=compensate)
    log: dict[str, list] = {
        k: []
        for k in ("v_obs", "v_used", "predicted", "c_opt", "joints", "command", "a_s", "v_true")
    }
    for k in range(n_steps):
        p_in = obs["joints"].astype(float)
        v_obs = largest_blob_center(obs["image"])
        if a_s_schedule is not None:
            selector.a_s = float(a_s_schedule[k])
        v_f, predicted = source.update(v_obs)
        if v_f is None:
            p_out, c_opt = p_in, -1
            v_f = np.full(2, np.nan)
        else:
            sel = selector.select(p_in, v_f)
            p_out, c_opt = sel.p_out, sel.c_opt
            source.executed(selector.visual_effect(c_opt))
        log["v_obs"].append(v_obs)
        log["v_used"].append(np.asarray(v_f, dtype=float))
        log["predicted"].append(predicted)
        log["c_opt"].append(c_opt)
        log["joints"].append(p_in)
        log["command"].append(np.clip(p_out, 0.0, 1.0))
        log["a_s"].append(selector.a_s)
        log["v_true"].append(info["cup_image"])
        obs, _, _, _, info = env.step(np.clip(p_out, 0.0, 1.0).astype(np.float32))
    out = {k: np.asarray(v) for k, v in log.items()}
    seen = np.all(out["v_obs"] >= 0, axis=1)
    e_obs = np.linalg.norm(out["v_obs"] - V_GOAL, axis=1)
    out["e_obs"] = np.where(seen, e_obs, np.nan)
    vt = out["v_true"]
    out["e_true"] = np.where(
        np.all(np.isfinite(vt), axis=1), np.linalg.norm(np.nan_to_num(vt) - V_GOAL, axis=1), 2.0
    )
    return out


# -- Fig. 4: jumps ------------------------------------------------------------------------------
JUMP_DEG = (8.0, 28.0)
"""Jump sizes of the Fig. 4 protocol (degrees): at least 8° in azimuth or elevation, at most
28° in azimuth (and 20° in elevation)."""
UNTAUGHT_JUMP_DEG = (28.0, 30.0)
"""Azimuth jumps never used by the protocol (nor taught: a basic sequence turns the head by
8°): 28–30° seen from the neck, just inside half the 60.9° field of view (30.45°)."""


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
        a0 = _angles(pts[-1])
        a1 = _angles(q)
        d = np.abs(a1 - a0)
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
    m = P3Models(CTRNN.load(mdir / "self_motion"), CTRNN.load(mdir / "feature"), mdir)
    rng = resolve_rng(seed)
    targets = jump_targets(rng, n_jumps, azimuth)
    jump_s = 0.25
    motion = CupMotion.jumps(targets, hold_s=hold * DT_S, jump_s=jump_s)
    n_steps = int(math.floor(motion.duration / DT_S))
    log = run_episode(m, motion, n_steps, seed=int(rng.integers(2**31)))
    t = np.arange(n_steps) * DT_S
    residuals, jump_steps = [], []
    for j in range(1, n_jumps + 1):
        start = j * hold * DT_S + (j - 1) * jump_s  # this jump starts
        end = start + jump_s + hold * DT_S  # the next jump starts (or the episode ends)
        k_start = int(np.searchsorted(t, start))
        k_end = int(np.searchsorted(t, end - 1e-9)) - 1
        jump_steps.append(k_start)
        residuals.append(float(log["e_obs"][min(k_end, n_steps - 1)]))
    return {k: v.tolist() for k, v in log.items()} | {
        "residuals": residuals,
        "jump_steps": jump_steps,
    }


def tracking_runs(ctx: RunContext) -> list[dict[str, Any]]:
    """The Fig. 4 trials (cached stage ``p3-tracking``), shared by Figs. 4, 5 and 6."""
    m = models(ctx)
    sz = sizes(ctx.scale)
    params = {
        "models": m.directory.name,
        "trials": sz["jump_trials"],
        "jumps": sz["jumps_per_trial"],
        "hold": sz["hold_steps"],
    }

    def build(tmp: Path) -> None:
        rng = resolve_rng(ctx.seed + 4)
        seeds = [int(s) for s in rng.integers(0, 2**31, size=sz["jump_trials"])]
        args = [
            (m.directory, s, sz["jumps_per_trial"], sz["hold_steps"], i)
            for i, s in enumerate(seeds)
        ]
        runs = ctx.map(jump_trial, args)
        (tmp / "runs.json").write_text(json.dumps(runs), "utf-8")

    path = ctx.artifact("p3-tracking", params, build)
    runs = json.loads((path / "runs.json").read_text("utf-8"))
    for r in runs:
        for k, v in r.items():
            r[k] = np.asarray(v, dtype=float)
    return runs


def untaught_jump_runs(ctx: RunContext) -> list[dict[str, Any]]:
    """Fig. 4 trials with jumps of :data:`UNTAUGHT_JUMP_DEG` (cached stage ``p3-untaught``).

    As many trials and jumps as :func:`tracking_runs`, with other seeds; only the residuals
    and the jump steps are kept.
    """
    m = models(ctx)
    sz = sizes(ctx.scale)
    params = {
        "models": m.directory.name,
        "trials": sz["jump_trials"],
        "jumps": sz["jumps_per_trial"],
        "hold": sz["hold_steps"],
        "azimuth_deg": UNTAUGHT_JUMP_DEG,
    }

    def build(tmp: Path) -> None:
        rng = resolve_rng(ctx.seed + 40)
        seeds = [int(s) for s in rng.integers(0, 2**31, size=sz["jump_trials"])]
        args = [
            (m.directory, s, sz["jumps_per_trial"], sz["hold_steps"], i, UNTAUGHT_JUMP_DEG)
            for i, s in enumerate(seeds)
        ]
        runs = [
            {"residuals": r["residuals"], "jump_steps": r["jump_steps"]}
            for r in ctx.map(jump_trial, args)
        ]
        (tmp / "runs.json").write_text(json.dumps(runs), "utf-8")

    path = ctx.artifact("p3-untaught", params, build)
    return json.loads((path / "runs.json").read_text("utf-8"))


def seen_mask(v_obs: np.ndarray) -> np.ndarray:
    """(T,) True where the blob was seen."""
    return np.array([is_seen(v) for v in v_obs])


def _load(mdir: Path) -> P3Models:
    return P3Models(CTRNN.load(mdir / "self_motion"), CTRNN.load(mdir / "feature"), mdir)


# -- Fig. 7: occlusion --------------------------------------------------------------------------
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
    m = _load(mdir)
    rng = resolve_rng(seed)
    motion, sheet, n_steps = occlusion_setup(rng)
    world_seed = int(rng.integers(2**31))
    start_v = motion.position(0.0)
    # start looking at the cup (the robot has been tracking it): aim the head at it
    yaw = math.atan2(start_v[1], start_v[0])
    from anticipation.world.head import normalise_joints

    start = normalise_joints(np.array([yaw, 0.0]))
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
        first, length = _longest_loss(seen)
        k = first + length
        err = float(log["e_obs"][k]) if length > 0 and k < n_steps else float("nan")
        out[mode] = {kk: v.tolist() for kk, v in log.items()}
        out[mode] |= {"reappear_error": err, "loss_start": first, "loss_length": length}
    return out


def _longest_loss(seen: np.ndarray) -> tuple[int, int]:
    """Start and length of the longest run of ``False`` in ``seen`` after the first sighting."""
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


# -- Fig. 8: switching --------------------------------------------------------------------------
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
    m = _load(mdir)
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


def pyplot():
    """Matplotlib's pyplot on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def scale_note(ctx: RunContext) -> str:
    """One sentence on the sizes used at this scale."""
    sz = sizes(ctx.scale)
    return (
        f"Scale {ctx.scale}: self-motion CTRNN {sz['sm_epochs']} epochs on 5 sequences of "
        f"{sz['sm_samples']} samples; feature CTRNN {sz['obj_epochs']} epochs on "
        f"{sz['obj_sequences']} cup sequences of 30-60 samples."
    )


def self_motion_offsets(m: P3Models, c_opt: np.ndarray) -> np.ndarray:
    """Cumulative predicted visual effect of the executed commands, (T + 1, 2).

    ``S[k]`` is the sum over cycles ``i < k`` of ``v_s(c_i, M2) - v_ref`` (0 where the head
    stopped, ``c_i = -1``); the same quantity :class:`FeatureSource` accumulates.
    """
    sel = PredictiveActionSelector(m.self_motion)
    effects = np.array([sel.visual_effect(c) for c in range(sel.n_contexts)])
    steps = np.array([effects[int(c)] if c >= 0 else np.zeros(2) for c in c_opt])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])
