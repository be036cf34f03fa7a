"""Seeds: accept an int or a Generator, resolve once, pass it down (no global random state)."""

from __future__ import annotations

import numpy as np
import torch

SeedLike = int | np.random.Generator | None


def resolve_rng(seed: SeedLike) -> np.random.Generator:
    """Return a NumPy generator for ``seed``.

    Args:
        seed: an int (a fresh ``default_rng(seed)``), an existing generator (returned as is, so
            that the caller's stream continues), or ``None`` (fresh entropy; not reproducible).
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or isinstance(seed, int | np.integer):
        return np.random.default_rng(seed)
    raise TypeError(f"seed must be an int, a numpy Generator or None; got {type(seed).__name__}")


def spawn_seed(rng: np.random.Generator) -> int:
    """Draw a 63-bit integer seed from ``rng`` for a child component (e.g. a torch generator)."""
    return int(rng.integers(0, 2**63 - 1))


def torch_generator(seed: SeedLike) -> torch.Generator:
    """Return a CPU ``torch.Generator`` seeded deterministically from ``seed``."""
    rng = resolve_rng(seed)
    gen = torch.Generator(device="cpu")
    gen.manual_seed(spawn_seed(rng))
    return gen
