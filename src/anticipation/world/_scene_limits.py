"""Limits that keep a hostile or malformed scene file from hanging, exhausting or crashing a loader.

A scene file is read only when it is a regular file (checked with :func:`os.stat` before it is
opened, and again on the open descriptor, so a FIFO or ``/dev/zero`` is never read), with one
bounded read of at most :data:`MAX_SCENE_BYTES`, and decoded as strict UTF-8. Its YAML is parsed
in two passes: a streaming pass over the parser's events that refuses aliases (the scenes never
need them, and they are what a "billion laughs" file is made of), nesting deeper than
:data:`MAX_YAML_DEPTH` and more than :data:`MAX_YAML_NODES` nodes, before anything is built;
then the safe constructor (tags never execute), which also refuses duplicate mapping keys and
over-long numbers. Every problem is a :class:`~anticipation.errors.SceneError` naming the file
and, where there is one, the line.

:func:`brick_overlap_candidates` finds the brick pairs that may overlap with a uniform grid and a
closed-form separating-axis test for rectangles, so that checking :data:`MAX_BRICKS` bricks
needs memory linear in their number, not the ``K x K`` table a direct comparison needs.
"""

from __future__ import annotations

import os
import reprlib
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from anticipation.errors import SceneError

MAX_SCENE_BYTES = 1 << 20
"""Largest scene file read (1 MiB; the shipped scenes are under 4 KiB)."""

MAX_BRICKS = 5000
"""Most bricks a scene may hold (the shipped scenes have at most 30)."""

MAX_YAML_DEPTH = 16
"""Deepest nesting of YAML collections in a scene file (a scene needs 4)."""

MAX_YAML_NODES = 100_000
"""Most YAML nodes in a scene file (a brick takes at most 12: :data:`MAX_BRICKS` fit)."""

MAX_NUMBER_CHARS = 1000
"""Longest YAML integer or float literal (refused before conversion: Python refuses ints of more
than 4300 digits, and YAML 1.1's base-60 integers cost time quadratic in their length)."""

COORD_LIMIT_M = 1e4
"""Positions, the border's semi-axes and ``distance_m`` lie within +-10 km (m)."""

SIZE_RANGE_M = (1e-3, 10.0)
"""A brick's length, width and height lie in [1 mm, 10 m]."""

ANGLE_LIMIT_DEG = 36_000.0
"""Headings and yaws lie within +-100 turns (deg)."""

_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlong = 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 5
_REPR.maxlevel = 2


def short(value: Any) -> str:
    """``repr(value)`` cut to at most 120 characters, safe to quote in an error message."""
    try:
        text = _REPR.repr(value)
    except Exception:  # e.g. an int of more than 4300 digits has no repr
        return f"<{type(value).__name__}>"
    return text if len(text) <= 120 else text[:117] + "..."


def read_scene_text(path: Path) -> str:
    """The text of the scene file ``path``: a regular file of at most 1 MiB, UTF-8.

    Raises:
        SceneError: the file is missing or unreadable, is not a regular file (a directory,
            FIFO, device, socket), is larger than :data:`MAX_SCENE_BYTES`, or is not UTF-8.
    """
    try:
        info = os.stat(path)
        _check_regular(path, info)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
        with os.fdopen(fd, "rb") as f:
            _check_regular(path, os.fstat(f.fileno()))  # replaced between stat and open
            data = f.read(MAX_SCENE_BYTES + 1)
    except SceneError:
        raise
    except OSError as exc:
        raise SceneError(f"{path}: cannot read the scene file ({exc.strerror})") from exc
    except ValueError as exc:  # e.g. an embedded NUL in the path
        raise SceneError(f"{short(str(path))}: cannot read the scene file ({exc})") from exc
    if len(data) > MAX_SCENE_BYTES:
        raise _too_large(path, len(data))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(
            f"{path}: is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
            "allowed: a UTF-8 encoded scene file (re-save it as UTF-8)"
        ) from None


def _check_regular(path: Path, info: os.stat_result) -> None:
    mode = info.st_mode
    if not stat.S_ISREG(mode):
        kind = (
            "a directory"
            if stat.S_ISDIR(mode)
            else "a FIFO (named pipe)"
            if stat.S_ISFIFO(mode)
            else "a character device"
            if stat.S_ISCHR(mode)
            else "a block device"
            if stat.S_ISBLK(mode)
            else "a socket"
            if stat.S_ISSOCK(mode)
            else "not a regular file"
        )
        raise SceneError(f"{path}: is {kind}; allowed: a regular scene file (.yaml)")
    if info.st_size > MAX_SCENE_BYTES:
        raise _too_large(path, info.st_size)


def _too_large(path: Path, size: int) -> SceneError:
    what = f"{size} bytes" if size <= MAX_SCENE_BYTES + 1 else "more than that"
    return SceneError(
        f"{path}: is larger than {MAX_SCENE_BYTES} bytes ({what}); "
        f"allowed: a scene file of at most {MAX_SCENE_BYTES // (1 << 20)} MiB"
    )


_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _SceneLoader(_BASE):  # type: ignore[misc, valid-type]
    """The safe loader, refusing duplicate keys and over-long numbers (see the module)."""

    source = "<scene>"

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # unhashable: the base class reports it
                    continue
                line = key_node.start_mark.line + 1
                if first is not None:
                    raise SceneError(
                        f"{self.source}: line {line}: duplicate key {short(key)} (first at line "
                        f"{first}); allowed: each key once per mapping"
                    )
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


def _bounded_number(kind: str):
    base = getattr(yaml.SafeLoader, f"construct_yaml_{kind}")

    def construct(loader: _SceneLoader, node):
        if len(node.value) > MAX_NUMBER_CHARS:
            raise SceneError(
                f"{loader.source}: line {node.start_mark.line + 1}: a number of "
                f"{len(node.value)} characters ({short(node.value)}); allowed: numbers of at "
                f"most {MAX_NUMBER_CHARS} characters"
            )
        return base(loader, node)

    return construct


for _kind in ("int", "float"):
    _SceneLoader.add_constructor(f"tag:yaml.org,2002:{_kind}", _bounded_number(_kind))


def parse_scene_yaml(text: str, source: str) -> Any:
    """The YAML document in ``text`` as plain Python data, within the module's limits.

    Raises:
        SceneError: not YAML, several documents, an alias, too deep, too many nodes, a
            duplicate key, an over-long number, or a tag outside the safe set.
    """
    try:
        _prescan(text, source)
        loader = _SceneLoader(text)
        loader.source = source
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()
    except SceneError:
        raise
    except yaml.YAMLError as exc:
        message = str(exc)
        if len(message) > 600:
            message = message[:600] + " ..."
        raise SceneError(f"{source}: not valid YAML: {message}") from exc
    except (RecursionError, MemoryError, ValueError, OverflowError) as exc:
        raise SceneError(
            f"{source}: cannot parse the YAML ({type(exc).__name__}: {short(str(exc))})"
        ) from None


def _prescan(text: str, source: str) -> None:
    """Walk the parser's events: no aliases, bounded depth and node count."""
    loader = _BASE(text)
    depth = nodes = 0
    try:
        while loader.check_event():
            event = loader.get_event()
            if isinstance(event, yaml.AliasEvent):
                raise SceneError(
                    f"{source}: line {event.start_mark.line + 1}: YAML alias "
                    f"*{short(event.anchor)[1:-1]}; allowed: scene files without aliases "
                    "(write each value out)"
                )
            if isinstance(event, yaml.CollectionStartEvent):
                depth += 1
                if depth > MAX_YAML_DEPTH:
                    raise SceneError(
                        f"{source}: line {event.start_mark.line + 1}: YAML nested more than "
                        f"{MAX_YAML_DEPTH} levels deep; allowed: at most {MAX_YAML_DEPTH} levels"
                    )
            elif isinstance(event, yaml.CollectionEndEvent):
                depth -= 1
            if isinstance(event, yaml.NodeEvent):
                nodes += 1
                if nodes > MAX_YAML_NODES:
                    raise SceneError(
                        f"{source}: more than {MAX_YAML_NODES} YAML nodes; allowed: at most "
                        f"{MAX_YAML_NODES} (at most {MAX_BRICKS} bricks)"
                    )
    finally:
        loader.dispose()


def overlapping_box_pairs(
    lo: np.ndarray, hi: np.ndarray, cells_per_box: int = 16
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Chunks ``(i, j)`` (``i < j``) of the pairs of boxes ``[lo, hi]`` (``(K, 2)``) that overlap.

    Boxes go into the cells of a uniform grid they cover (the cell side starts at the median box
    size and doubles until there are at most ``cells_per_box * K`` entries); a pair is tested in
    the one cell holding the lower corner of the two boxes' intersection, so it comes out once.
    Each chunk holds at most one pair per grid entry: memory is ``O(K)``; time is ``O(K)`` for
    boxes of similar sizes that do not pile up, and never worse than the ``K (K - 1) / 2`` pairs.
    """
    k = len(lo)
    if k < 2:
        return
    h = max(float(np.median((hi - lo).max(axis=1))), 1e-6)
    while True:
        c0 = np.floor(lo / h).astype(np.int64)
        c1 = np.floor(hi / h).astype(np.int64)
        n = c1 - c0 + 1
        counts = n[:, 0] * n[:, 1]
        if counts.sum() <= cells_per_box * k:
            break
        h *= 2.0
    box = np.repeat(np.arange(k), counts)
    r = np.arange(box.size) - np.repeat(np.cumsum(counts) - counts, counts)
    ny = n[box, 1]
    cx = c0[box, 0] + r // ny
    cy = c0[box, 1] + r % ny
    key = (cx - cx.min()) * (int(cy.max() - cy.min()) + 1) + (cy - cy.min())
    order = np.lexsort((box, key))
    key, box, cx, cy = key[order], box[order], cx[order], cy[order]
    first = np.r_[True, key[1:] != key[:-1]]
    starts = np.flatnonzero(first)
    end = np.r_[starts[1:], key.size][np.cumsum(first) - 1]
    active = np.flatnonzero(end - np.arange(key.size) > 1)
    x0, y0, x1, y1 = lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]  # 1-D columns index faster
    d = 1
    while active.size:
        i, j = box[active], box[active + d]
        lx, ly = np.maximum(x0[i], x0[j]), np.maximum(y0[i], y0[j])
        here = (np.minimum(x1[i], x1[j]) > lx) & (np.minimum(y1[i], y1[j]) > ly)
        here &= (np.floor(lx / h) == cx[active]) & (np.floor(ly / h) == cy[active])
        if here.any():
            yield i[here], j[here]
        d += 1
        active = active[end[active] - active > d]


def brick_overlap_candidates(
    rects: np.ndarray, polys: np.ndarray
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Chunks ``(i, j)`` of the brick pairs that may overlap, for an exact test by the caller.

    ``rects`` is ``(K, 5)``: centre x, y, yaw (rad), half length, half width; ``polys`` the
    footprints ``(K, 4, 2)``. A pair is kept when its bounding boxes meet
    (:func:`overlapping_box_pairs`) and its separating-axis overlap, in closed form for two
    rectangles (about 50 ns a pair), is not clearly negative: touching pairs are kept.
    """
    x, y, yaw, hl, hw = rects.T
    cos, sin = np.cos(yaw), np.sin(yaw)
    for i, j in overlapping_box_pairs(polys.min(axis=1), polys.max(axis=1)):
        dx, dy = x[j] - x[i], y[j] - y[i]
        delta = yaw[j] - yaw[i]
        c, s = np.abs(np.cos(delta)), np.abs(np.sin(delta))
        # overlap of the projections on each rectangle's two axes: r_i + r_j - |d . axis|
        depth = np.minimum.reduce(
            [
                hl[i] + hl[j] * c + hw[j] * s - np.abs(dx * cos[i] + dy * sin[i]),
                hw[i] + hl[j] * s + hw[j] * c - np.abs(dy * cos[i] - dx * sin[i]),
                hl[j] + hl[i] * c + hw[i] * s - np.abs(dx * cos[j] + dy * sin[j]),
                hw[j] + hl[i] * s + hw[i] * c - np.abs(dy * cos[j] - dx * sin[j]),
            ]
        )
        keep = depth > -1e-6
        if keep.any():
            yield i[keep], j[keep]
