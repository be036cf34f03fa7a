"""The problem sizes every command and experiment runs at: one list for the whole package.

``tiny``: the end-to-end test (seconds); ``quick``: the default (minutes on 2 cores);
``paper``: the papers' sizes. This module imports nothing, so the CLI can build ``--help``
from it without loading numpy or torch.
"""

from __future__ import annotations

SCALES = ("tiny", "quick", "paper")
"""Allowed values of every ``scale`` argument and ``--scale`` option, smallest first."""
