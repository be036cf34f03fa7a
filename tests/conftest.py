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
