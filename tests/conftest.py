"""Shared fixtures: seeded generators and a temporary directory per test."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

os.environ.setdefault("MPLBACKEND", "Agg")

# Under CI the property tests draw the same examples on every run (derandomize), so a CI
# failure reproduces locally with CI=true; elsewhere they explore new examples each run and
# print the blob that replays a failure.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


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
