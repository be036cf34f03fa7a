"""anticipation: perception and action selection through sensorimotor anticipation.

A robot learns forward models from its own random exploration and then, standing still,
"imagines" the images its movements would produce to judge the world: how far an obstacle is,
whether obstacles form a dead end or a passage, whether it stands in the centre of a circle,
which motor sequence reaches a goal, how to keep tracking a hidden object.

The layers (docs/INTERFACES.md; the import-linter contract in pyproject.toml) are ``world`` →
``sensing`` → ``explore`` → ``models``/``denoise`` → ``simulate`` → ``experiments``; a lower
layer never imports a higher one, and mental simulation sees only observations and motor
commands.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("anticipation")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
