"""One re-planning cycle of the act loop (image -> simulated plan -> command) vs one step.

Measured in the same run: the baseline is one anticipation step (forward model + denoiser on a
batch of 1), then one full re-planning cycle of ``act.planners.AvoidancePlanner`` (retina
processing of a camera image, P1's avoidance rules simulated to their verdict or the horizon)
and of the learned policy (three candidate commands per mental image). Printed as ms and as
ratios to the per-step cost. Target (issue 16): <= 50 ms per cycle.

Models: ``--forward DIR --denoiser DIR`` (trained ones), or untrained small ones built here
(the default; the plan then runs to the horizon, the worst case).

    python benchmarks/bench_drive.py --threads 1 [--forward F --denoiser D] [--horizon 40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch


def _best(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--forward", default=None)
    ap.add_argument("--denoiser", default=None)
    ap.add_argument("--horizon", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scene", default="p1-deadend/16-arc-exit")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)

    from anticipation.act.learned import CANDIDATES, ContactClassifier, LearnedAvoidancePlan
    from anticipation.act.planners import AvoidancePlanner
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.registry import load_forward_model
    from anticipation.sensing.retina import Retina
    from anticipation.simulate.plans import AvoidancePlan, retina_sectors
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
        source = "trained models"
    else:
        from anticipation.models.pixel_mlp import PixelForwardModel

        forward = PixelForwardModel(epochs=0, progress=False, seed=0)
        frames = np.stack([image] * 4)
        forward.fit(_Tiny(frames))
        denoiser, source = None, "untrained models (worst case: the plan runs to the horizon)"
    anticipator = Anticipator(forward, denoiser)
    x = torch.from_numpy(image[None])
    c = torch.tensor([[60.0, 60.0]])
    step = _best(lambda: anticipator.step(x, c), a.repeat * 4)
    rules = AvoidancePlanner(anticipator, AvoidancePlan(), retina_sectors(retina), a.horizon)
    rng = np.random.default_rng(0)
    clf = ContactClassifier(epochs=5).fit(
        rng.random((60, 40, 40)), CANDIDATES[rng.integers(0, 3, 60)], rng.random(60) < 0.3
    )
    plan = LearnedAvoidancePlan(clf)
    learned = AvoidancePlanner(anticipator, plan, plan.reader, a.horizon)
    print(f"bench_drive: {source}, horizon {a.horizon}, {a.threads} thread(s)")
    print(f"  baseline: one anticipation step (batch 1)  {1000 * step:8.2f} ms")
    for name, planner in (("rules", rules), ("learned", learned)):
        res = {}

        def cycle(planner=planner, res=res):
            res["d"] = planner.plan_from(retina.process(rgb))

        t = _best(cycle, a.repeat)
        d = res["d"]
        print(
            f"  cycle ({name}): {1000 * t:8.2f} ms, {d.steps} prediction steps, verdict "
            f"{d.verdict}; ratio to one step {t / step:6.1f}; per prediction step "
            f"{t / max(d.steps, 1) / step:5.2f} x baseline; target <= 50 ms: "
            f"{'met' if t <= 0.05 else 'missed'}"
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
