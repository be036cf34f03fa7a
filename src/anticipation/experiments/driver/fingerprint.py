"""The code fingerprint of an experiment: a hash of the source its result depends on.

The result cache (:mod:`~anticipation.experiments.driver.result_cache`) keys a finished
experiment's stored result by this fingerprint, so that editing any module the experiment uses
reruns it, while editing an unrelated module (or upgrading a third-party package) does not. The
modules are found statically, by reading ``import`` statements (at module level and inside
functions, absolute and relative) from the experiment's module outwards, so a module that is
imported only on some code path still counts.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import anticipation

__all__ = ["code_fingerprint"]


def code_fingerprint(fn: Callable[..., Any]) -> str:
    """A hash of the source an experiment's result depends on.

    Covers the module that defines ``fn``, every ``anticipation`` module it imports (directly
    or through other ``anticipation`` modules, at module level or inside functions), the
    packages' ``__init__`` files on the way, and the package's data files (shipped scenes).
    Third-party code is not covered: a result computed with another numpy stays valid.

    Args:
        fn: the experiment's ``run`` function.

    Returns:
        16 hex digits.
    """
    root = Path(anticipation.__file__).resolve().parent
    while isinstance(fn, functools.partial):
        fn = fn.func
    start = getattr(fn, "__module__", None) or type(fn).__module__
    files: set[Path] = set()
    seen: set[str] = set()
    todo = [start]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        path = _module_file(name, root)
        if path is None:
            continue
        files.add(path)
        todo.extend(_parents(name))
        todo.extend(_imports(path, name))
    files.update(p for p in root.rglob("*") if p.is_file() and _is_data_file(p))
    digest = hashlib.sha256()
    for path in sorted(files):
        try:
            label = path.relative_to(root).as_posix()
        except ValueError:
            label = path.name
        digest.update(label.encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def _is_data_file(path: Path) -> bool:
    return "__pycache__" not in path.parts and path.suffix in {".yaml", ".yml", ".json"}


def _module_file(name: str, root: Path) -> Path | None:
    """The source file of module ``name``: inside the package by its path, else its ``__file__``."""
    if name == "anticipation" or name.startswith("anticipation."):
        base = root.joinpath(*name.split(".")[1:])
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                return candidate
        return None
    module = sys.modules.get(name)
    file = getattr(module, "__file__", None)
    return Path(file).resolve() if file and str(file).endswith(".py") else None


def _parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _imports(path: Path, module: str) -> list[str]:
    """``anticipation`` modules that ``path`` (the source of ``module``) imports anywhere."""
    try:
        tree = ast.parse(path.read_text("utf-8"), filename=str(path))
    except (OSError, SyntaxError, ValueError):
        return []
    is_package = path.name == "__init__.py"
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = module.split(".")
                keep = len(parts) - node.level + (1 if is_package else 0)
                base = ".".join(parts[:keep] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            names.append(base)
            names.extend(f"{base}.{alias.name}" for alias in node.names)
    return [n for n in names if n == "anticipation" or n.startswith("anticipation.")]
