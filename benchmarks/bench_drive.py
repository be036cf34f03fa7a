"""One re-planning cycle of the act loop (image -> simulated plan -> command) vs one step.

Issue 16's target: one re-planning cycle <= 50 ms for the avoidance plan with a batch of
candidate plans, benchmarked beside the per-step cost. Measured in the same run:

* the baseline: one anticipation step (forward model, then the denoiser when there is one), on a
  batch of 1 and on a batch of the ``--candidates`` plans, and the bare rollout: that many steps
  chained over the horizon (each output the next input), nothing read or decided;
* the full cycle over the whole horizon (``--horizon``, default ``act.pass``'s for P1's rules,
  ``experiments.act._drives.RULES_HORIZON`` = 12; it was 40 before 2026-12-18): retina
  processing of a camera image, then the plan simulated for every one of the horizon's steps
  (its verdict ignored, so that no early "dead end"/"passage" shortens it), with the sector
  reading and the rules' decision at every step. Once for P1's rules alone (batch 1), and once
  for a batch of candidate plans advanced together (candidate k holds the learned policy's
  command k mod 3: gentle left, forward, gentle right). Printed: ms per cycle, ms per
  prediction step beside the baseline step, the ratios to horizon x step and to the bare
  rollout, and the target line;
* the cycle as the drive runs it: the rules (``--horizon``) and the learned policy (its own
  horizon, ``LEARNED_HORIZON`` = 12; 40 before 2026-12-18) simulated to their verdict or the
  horizon, whichever comes first (with trained models a verdict often comes early). The
  learned policy simulates three branches per start image as one batch (greedy, and the gentle
  turns held first: ``LearnedAvoidancePlan.branch_hold``), so its cycle counts 3 × 12
  prediction steps and reads the contact risk of 3 candidates on each of the 3 images.

Models: ``--forward DIR [--denoiser DIR]`` (trained ones; ``act.pass`` uses P1's Eq. 1 forward
model with a q = 5 denoiser), or by default an untrained pixel forward model built here and no
denoiser (it never gives a verdict, so every plan runs to the horizon).

    python benchmarks/bench_drive.py --threads 1 [--forward F --denoiser D] [--horizon 12]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

TARGET_S = 0.050
"""Issue 16: one re-planning cycle at most 50 ms (a 2 Hz robot)."""


def _best(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def _target(t: float) -> str:
    return f"target <= {1000 * TARGET_S:.0f} ms: {'met' if t <= TARGET_S else 'MISSED'}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--forward", default=None)
    ap.add_argument("--denoiser", default=None)
    from anticipation.experiments.act import LEARNED_HORIZON, RULES_HORIZON

    ap.add_argument("--horizon", type=int, default=RULES_HORIZON)
    ap.add_argument("--candidates", type=int, default=3, help="candidate plans per batch")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scene", default="p1-deadend/16-arc-exit")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)

    from anticipation.act.learned import CANDIDATES, ContactClassifier, LearnedAvoidancePlan
    from anticipation.act.planners import AvoidancePlanner
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.registry import load_forward_model
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import CONTINUE, AvoidancePlan, retina_sectors, run_rule_plan
    from anticipation.simulate.rollout import Anticipator
    from anticipation.world.pioneer import PioneerWorld
    from anticipation.world.scene import load_shipped

    world = PioneerWorld(load_shipped(a.scene), seed=0)
    retina = Retina(world.camera)
    rgb = world.observe()
    image = retina.process(rgb)
    if a.forward:
        forward = load_forward_model(a.forward)
        denoiser = PatchDenoiser.load(a.denoiser) if a.denoiser else None
        source = f"trained models ({a.forward}{', ' + a.denoiser if a.denoiser else ''})"
    else:
        from anticipation.models.pixel_mlp import PixelForwardModel

        forward = PixelForwardModel(epochs=0, progress=False, seed=0)
        # every pixel changes between the frames: all 1 600 pixel MLPs are active (worst case)
        frames = np.random.default_rng(0).random((4, *image.shape)).astype(np.float32)
        forward.fit(_Tiny(frames))
        denoiser, source = None, "untrained pixel forward model, no denoiser"
    anticipator = Anticipator(forward, denoiser)
    b = a.candidates
    steps, chained = {}, {}
    for n in sorted({1, b}):
        x = torch.from_numpy(np.repeat(image[None], n, axis=0))
        c = torch.from_numpy(np.tile(CANDIDATES[1], (n, 1)))
        steps[n] = _best(lambda x=x, c=c: anticipator.step(x, c), a.repeat * 4)

        def rollout(x=x, c=c):
            y = x
            for _ in range(a.horizon):
                y = anticipator.step(y, c)

        chained[n] = _best(rollout, a.repeat)
    print(f"bench_drive: {source}; {a.scene}; horizon {a.horizon}; {a.threads} thread(s)")
    for n in sorted(steps):
        print(
            f"  baseline, batch {n}: one anticipation step {1000 * steps[n]:7.2f} ms; "
            f"{a.horizon} chained steps (the bare rollout) {1000 * chained[n]:8.2f} ms = "
            f"{1000 * chained[n] / a.horizon:6.2f} ms per step"
        )

    sectors = retina_sectors(retina)
    rules = AvoidancePlan()

    def full_horizon(n: int, commands) -> float:
        def decide(sec):
            cmds = rules.decide(sec)[0] if commands is None else commands[: len(sec)]
            return cmds, np.full(len(sec), CONTINUE, np.int8)  # verdict ignored: all H steps

        def cycle():
            start = np.repeat(retina.process(rgb)[None], n, axis=0)
            res = run_rule_plan(decide, anticipator, start, sectors, a.horizon)
            assert int(res.steps.min()) == a.horizon
            return res.commands

        return _best(cycle, a.repeat)

    print(f"  full horizon ({a.horizon} prediction steps, verdicts ignored):")
    candidates = CANDIDATES[np.arange(b) % len(CANDIDATES)]
    for name, n, cmds in (
        ("P1's rules, 1 plan", 1, None),
        (f"{b} candidate plans", b, candidates),
    ):
        t = full_horizon(n, cmds)
        print(
            f"    cycle ({name}): {1000 * t:8.2f} ms = {1000 * t / a.horizon:6.2f} ms per "
            f"prediction step beside {1000 * steps[n]:6.2f} ms per anticipation step (batch "
            f"{n}); ratio to {a.horizon} x step {t / (a.horizon * steps[n]):5.2f}, to the bare "
            f"rollout {t / chained[n]:5.2f}; {_target(t)}"
        )

    rng = np.random.default_rng(0)
    clf = ContactClassifier(epochs=5).fit(
        rng.random((60, 40, 40)), CANDIDATES[rng.integers(0, 3, 60)], rng.random(60) < 0.3
    )
    plan = LearnedAvoidancePlan(clf)
    to_verdict = (
        ("rules", AvoidancePlanner(anticipator, rules, sectors, a.horizon)),
        ("learned", AvoidancePlanner(anticipator, plan, plan.reader, LEARNED_HORIZON)),
    )
    print("  to the verdict or the horizon (as the drive runs it; batch 1):")
    for name, planner in to_verdict:
        res = {}

        def cycle(planner=planner, res=res):
            res["d"] = planner.plan_from(retina.process(rgb))

        t = _best(cycle, a.repeat)
        d = res["d"]
        print(
            f"    cycle ({name}): {1000 * t:8.2f} ms, {d.steps} prediction steps, verdict "
            f"{d.verdict}; ratio to one step {t / steps[1]:6.1f}; per prediction step "
            f"{t / max(d.steps, 1) / steps[1]:5.2f} x baseline; {_target(t)}"
        )


class _Tiny:
    """A 3-pattern dataset for an untrained forward model (epochs=0)."""

    def __init__(self, frames):
        self.frames = frames
        self.src = np.array([0, 1, 2])
        self.dst = np.array([1, 2, 3])
        self.commands = np.array([[60, 60], [20, 50], [50, 20]], np.float32)
        self.sequence = np.zeros(3, np.int64)

    @property
    def n_patterns(self) -> int:
        return 3


if __name__ == "__main__":
    main()
