"""Lazy public names for package ``__init__`` modules (PEP 562).

A package lists its public names and the module that defines each; the module is imported the
first time one of its names is used. ``import anticipation.world`` therefore stays cheap (the
CLI builds ``--help`` without numpy or torch) while ``from anticipation.world import Scene``
and ``anticipation.world.Scene`` both work and ``dir()`` shows the curated names.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(
    package: str, exports: Mapping[str, str]
) -> tuple[list[str], Callable[[str], Any], Callable[[], list[str]]]:
    """``(__all__, __getattr__, __dir__)`` for a package whose names live in its modules.

    Args:
        package: the package's ``__name__``.
        exports: public name -> the module (relative to ``package``) that defines it.

    Returns:
        ``__all__`` (sorted names), a module ``__getattr__`` that imports the defining module
        on first use, and a ``__dir__`` listing the names.
    """
    names = sorted(exports)

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{module}"), name)

    def __dir__() -> list[str]:
        return names

    return names, __getattr__, __dir__
