"""The novelty gate of the patch denoiser: tiles that no unit explains stay as they are (issue 15).

P1's Algorithm 1 projects *every* non-blank patch onto the subspace of its best unit, however
far the patch lies from all of them. A mixture fitted to the exploration arenas has never seen
some patches of a test scene: the rows of thin bars that a wall of bricks makes near the
retina's rim. Projected, they merge or fade, and a front sector that holds a wall reads free.
Measured at paper scale (seed 0, q = 5, 16 validation set-ups and three steps towards each):
P1's denoiser alone loses 34 % of the obstacles of the world's *true* images, and about 40 % of
their non-blank tiles lie beyond the 99th percentile of the training patches' distances.

The gate (off by default: P1's Algorithm 1 exactly) asks of each patch whether the mixture
explains it: its best unit's normalised Mahalanobis distance (line 6, without prediction noise,
so that the question does not depend on the forward model) is compared with the ``quantile`` of
the same distance over that tile's own training patches. A patch beyond it is *novel*: its tile
is left as the forward model predicted it instead of being projected. A patch within it is
denoised exactly as in Algorithm 1.

The per-tile thresholds are computed once, from the training images, for every quantile of
:data:`NOVELTY_QUANTILES` (:func:`novelty_thresholds`; ``PatchDenoiser.fit`` stores them, a
model file written before the gate existed can get them with
``PatchDenoiser.calibrate_novelty``). Which quantile suits a forward model is a validation
choice (``experiments/p1/_runs.py``): a chain with more phantom blobs (Eq. 1) needs a higher
one, so that the phantoms still count as explained and are projected away.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # torch is imported where the thresholds are computed (the CLI imports this)
    import torch

NOVELTY_QUANTILES = (0.9, 0.95, 0.98, 0.99, 0.995, 0.998, 0.999, 1.0)
"""The quantiles of the training distances kept per tile; ``novelty_quantile`` is one of them."""
NEVER = float(np.finfo(np.float32).max)
"""The threshold of a tile without a mixture (no patch there is ever gated)."""


def novelty_thresholds(denoiser: Any, images: torch.Tensor, chunk: int = 256) -> np.ndarray:
    """Per-tile quantiles of the training patches' best-unit distances -> (len(Q), 100) float32.

    Args:
        denoiser: a fitted ``PatchDenoiser``.
        images: its training images [N, 40, 40] (on the denoiser's device).
        chunk: images per batched step (memory only).

    Returns:
        Row g holds, per tile, quantile NOVELTY_QUANTILES[g] of line 6's distance
        (s² = 0) of the best unit, over the tile's non-blank training patches; the float32
        maximum (finite, as model files must be) for a tile without a mixture, whose patches
        are set to background and never gated.
    """
    import torch

    dists, blanks = [], []
    for i in range(0, images.shape[0], chunk):
        d, b = denoiser.best_unit_distance(images[i : i + chunk])
        dists.append(d.cpu())
        blanks.append(b.cpu())
    dist = torch.cat(dists).double()  # (N, 100)
    blank = torch.cat(blanks)
    q = torch.tensor(NOVELTY_QUANTILES, dtype=torch.float64)
    out = np.full((len(NOVELTY_QUANTILES), dist.shape[1]), NEVER, dtype=np.float32)
    for k in range(dist.shape[1]):
        kept = dist[~blank[:, k], k]
        kept = kept[torch.isfinite(kept)]
        if kept.numel():
            out[:, k] = torch.quantile(kept, q).numpy().astype(np.float32)
    return out
