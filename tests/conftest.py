"""Shared fixtures: seeded generators and a temporary directory per test."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def rng() -> np.random.Generator:
    """A fixed-seed NumPy generator (tests must not use global random state)."""
    return np.random.default_rng(12345)


def pytest_configure(config: pytest.Config) -> None:
    """Run torch single-threaded in tests.

    The suite's networks are tiny; with several threads torch spends more time synchronising
    than computing (20-100x slower on a busy 2-core machine), and one thread also makes float
    reductions independent of the machine's core count.
    """
    import torch

    torch.set_num_threads(1)
