"""Recognising a dead end by a simulated recursive search for an exit (P1 §4.3, Figs. 1, 16, 17).

At each branching point the robot may curve left, ``(vL, vR) = (20, 50)`` mm/s, or right,
``(50, 20)``; each branch lasts two prediction steps (4 s). The direction tried first alternates
with the depth (left at the root by default), so that the first path tried is a zig-zag
forward (Fig. 1).
After every prediction step the stop conditions of §4.2 are read from the mental image: a dead
end cuts the branch, a passage ends the whole search with the verdict ``"passage"``. A branch
that reaches the maximum depth (the number of decisions along a path) without either is a leaf.
When no path finds a passage, the arrangement is a dead end. (P1 says only that the stop
conditions are "derived from the mental image as in section 4.2", where they are read after
every prediction step; reading them only at the end of a 4-s branch would let a branch drive
through an obstacle in its middle step, so they are read after every step here.)

P1 counts the prediction steps of this depth-first search (8001 for all 16 setups at depth 10).
Running it literally means one image per forward call, which leaves the batched rollout engine
idle. Here the tree is expanded *level by level*, every open node of every setup in one batch,
with the same verdict and the same step count as the depth-first search:

* the tree is the same whatever the order: a node's children exist iff the node's own mental
  image met no stop condition and its depth is below the maximum (the anticipator is a pure
  function of image and command);
* depth-first order is preorder with the first-tried child first, which is the lexicographic
  order of the paths written as tuples of choices (0 = tried first), a prefix before its
  extensions: exactly Python's tuple order;
* the depth-first search visits every node that precedes the preorder-first passage, and stops
  there. Level expansion keeps, per setup, the preorder-first passage found so far and expands
  only nodes that precede it; every node the depth-first search visits is therefore computed,
  and its count is the sum of the steps of computed nodes up to that passage. Nodes computed
  after it (at most one level's worth) are reported separately as ``computed_steps``.

The equality needs an anticipator whose output for one image does not depend on the other
images in the batch; floating-point matrix products of different batch sizes may differ in the
last bits, so on a learned model a threshold crossing can in rare cases come out differently
(``order="depth_first"`` runs the literal search for comparison).

For a sweep over the maximum depth (Fig. 16), :meth:`RecursiveSearch.sweep` expands the whole
tree once to the largest depth without stopping at the first passage; the result for every
smaller depth follows exactly from the truncated tree.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from anticipation.device import device_of
from anticipation.errors import ConfigError
from anticipation.simulate.plans import (
    CONTINUE,
    DEAD_END,
    PASSAGE,
    Sectors,
    StepModel,
    StopConditions,
    _as_tensor,
    _check_int,
    _check_sectors,
)

Path = tuple[int, ...]
"""A node of the search tree: the choices along its path, 0 = the direction tried first there."""


@dataclass
class SearchResult:
    """Outcome of the recursive search, one entry per start image.

    Attributes:
        max_depth: the maximum search depth used.
        verdicts: ``(B,)`` ``"passage"`` or ``"dead_end"``.
        steps: ``(B,)`` int64, prediction steps of the depth-first search (P1's count).
        computed_steps: ``(B,)`` int64, prediction steps actually computed (level order computes
            a few more, a sweep computes the whole tree; equal to ``steps`` in depth-first order).
        nodes: ``(B,)`` int64, branches visited by the depth-first search.
        paths: per start image, the choices of the path that found the passage, or ``None``.
        commands: per start image, ``(T, 2)`` mm/s the commands along that path (each branch's
            command repeated per prediction step, up to the step that found the passage), or
            ``None``.
        deepest: per start image, the first path (in depth-first order) of the greatest depth
            that the search visited, with the prediction steps of its last branch; for a figure
            of a dead end (for a passage, ``paths`` is the one to show).
        wall_s: seconds spent computing (for a sweep: the whole tree, shared by all depths).
    """

    max_depth: int
    verdicts: list[str]
    steps: np.ndarray
    computed_steps: np.ndarray
    nodes: np.ndarray
    paths: list[Path | None]
    commands: list[np.ndarray | None]
    deepest: list[tuple[Path, int]] = field(default_factory=list)
    wall_s: float = 0.0


@dataclass
class _Tree:
    """Per start image, every computed node: path -> (steps used, status code)."""

    nodes: list[dict[Path, tuple[int, int]]]
    root_status: np.ndarray


@dataclass(frozen=True)
class RecursiveSearch:
    """The recursive search for an exit of P1 §4.3.

    Attributes:
        max_depth: maximum number of branchings along a path (P1 Fig. 16 sweeps it; 10 for
            Fig. 17). 0 only reads the start image.
        left_mm_s: the left move ``(vL, vR)``, (20, 50) mm/s; the right move is the swapped pair.
        steps_per_branch: prediction steps per branch, 2 (a 4-s movement interval).
        first: the direction tried first at the root, default ``"left"`` (P1 Fig. 1 marks it
            with L or R, but only its caption survives, so this is a choice); it alternates
            with the depth.
        stop: the stop conditions of P1 §4.2 (6/8 px dead end, 20 px passage).
        order: ``"level"`` (batched, the default) or ``"depth_first"`` (one image at a time, the
            literal recursion; same verdicts and counts).
        batch_size: most images per anticipator call in level order.
    """

    max_depth: int = 10
    left_mm_s: tuple[float, float] = (20.0, 50.0)
    steps_per_branch: int = 2
    first: str = "left"
    stop: StopConditions = field(default_factory=StopConditions)
    order: str = "level"
    batch_size: int = 1024

    def __post_init__(self) -> None:
        _check_int("RecursiveSearch", "max_depth", self.max_depth, 0)
        _check_int("RecursiveSearch", "steps_per_branch", self.steps_per_branch, 1)
        _check_int("RecursiveSearch", "batch_size", self.batch_size, 1)
        if self.first not in ("left", "right"):
            raise ConfigError(
                f"RecursiveSearch: parameter 'first' must be 'left' or 'right'; got {self.first!r}."
            )
        if self.order not in ("level", "depth_first"):
            raise ConfigError(
                "RecursiveSearch: parameter 'order' must be 'level' or 'depth_first'; got "
                f"{self.order!r}."
            )
        if len(self.left_mm_s) != 2 or not self.left_mm_s[0] < self.left_mm_s[1]:
            raise ConfigError(
                "RecursiveSearch: parameter 'left_mm_s' must be a pair (vL, vR) with vL < vR; "
                f"got {self.left_mm_s!r}."
            )

    # -- the tree's geometry -------------------------------------------------------------------
    def command(self, depth: int, choice: int) -> tuple[float, float]:
        """The command of choice ``choice`` (0 = tried first) at a node of depth ``depth``.

        At the root (depth 0) the first choice is ``first``; at depth 1 the other direction, and
        so on (P1 Fig. 1).
        """
        left = self.first == "left"
        is_left = left ^ bool((depth + choice) % 2)
        vl, vr = self.left_mm_s
        return (vl, vr) if is_left else (vr, vl)

    def path_commands(self, path: Path, last_steps: int | None = None) -> np.ndarray:
        """Commands ``(T, 2)`` mm/s along ``path``, each branch's repeated ``steps_per_branch``.

        Args:
            path: the choices along a path.
            last_steps: prediction steps of the last branch (fewer when it stopped early).
        """
        rows: list[tuple[float, float]] = []
        for d, c in enumerate(path):
            n = self.steps_per_branch
            if d == len(path) - 1 and last_steps is not None:
                n = last_steps
            rows.extend([self.command(d, c)] * n)
        return np.array(rows, dtype=np.float32).reshape(-1, 2)

    def replay(self, anticipator: StepModel, image: Any, commands: np.ndarray) -> np.ndarray:
        """The mental images along one path of the search (P1 Fig. 17).

        Args:
            anticipator: the same anticipator the search ran on.
            image: the start image ``(40, 40)``.
            commands: ``(T, 2)`` mm/s, e.g. ``result.commands[b]`` or :meth:`path_commands`.

        Returns:
            float32 ``(T + 1, 40, 40)``, the start image first.
        """
        dev = device_of(anticipator)
        img = _as_tensor(np.asarray(image, dtype=np.float32)[None], dev)
        out = [img[0]]
        for cmd in np.asarray(commands, dtype=np.float32).reshape(-1, 2):
            img = _as_tensor(anticipator.step(img, torch.from_numpy(cmd[None].copy()).to(dev)), dev)
            out.append(img[0])
        return torch.stack(out).cpu().numpy()

    # -- public entry points -------------------------------------------------------------------
    def run(
        self,
        anticipator: StepModel,
        images: Any,
        sectors: Sectors,
        progress: bool | None = False,
    ) -> SearchResult:
        """Search from each start image ``(B, 40, 40)``; all start images share the batches.

        Returns:
            A :class:`SearchResult` with P1's depth-first counts.
        """
        start = time.perf_counter()
        if self.order == "depth_first":
            tree = self._depth_first(anticipator, images, sectors)
        else:
            tree = self._expand(anticipator, images, sectors, self.max_depth, True, progress)
        result = self._summarise(tree, self.max_depth)
        result.wall_s = time.perf_counter() - start
        return result

    def sweep(
        self,
        anticipator: StepModel,
        images: Any,
        sectors: Sectors,
        depths: Iterable[int],
        progress: bool | None = False,
    ) -> dict[int, SearchResult]:
        """Results for several maximum depths from one exhaustive expansion (P1 Fig. 16).

        The tree is expanded to ``max(depths)`` without stopping at passages found; the search
        with maximum depth ``D`` is its truncation to depth ``D``, so verdicts and depth-first
        counts equal those of separate runs. ``computed_steps`` and ``wall_s`` of every entry
        are those of the shared expansion.
        """
        depths = sorted({int(d) for d in depths})
        if not depths or depths[0] < 0:
            raise ConfigError(
                f"RecursiveSearch.sweep: 'depths' must be non-empty integers >= 0; got {depths}."
            )
        start = time.perf_counter()
        tree = self._expand(anticipator, images, sectors, depths[-1], False, progress)
        wall = time.perf_counter() - start
        out = {}
        for d in depths:
            out[d] = self._summarise(tree, d)
            out[d].wall_s = wall
        return out

    # -- level-order expansion -----------------------------------------------------------------
    def _step(self, anticipator: StepModel, images: torch.Tensor, cmds: torch.Tensor):
        parts = [
            _as_tensor(
                anticipator.step(images[i : i + self.batch_size], cmds[i : i + self.batch_size]),
                images.device,
            )
            for i in range(0, len(images), self.batch_size)
        ]
        return torch.cat(parts) if parts else images

    def _status(self, sectors: Sectors, images: torch.Tensor) -> np.ndarray:
        """Stop codes of ``images`` (copied to the host once, for the NumPy sector reader)."""
        if len(images) == 0:
            return np.zeros(0, dtype=np.int8)
        sec = _check_sectors(sectors(images.cpu().numpy()))
        if len(sec) != len(images):
            raise ConfigError(
                f"the sector reader returned {len(sec)} rows for {len(images)} images."
            )
        return self.stop.status(sec)

    def _expand(
        self,
        anticipator: StepModel,
        images: Any,
        sectors: Sectors,
        max_depth: int,
        stop_at_passage: bool,
        progress: bool | None,
    ) -> _Tree:
        dev = device_of(anticipator)  # the images of a level stay there
        start = _as_tensor(images, dev)
        n = len(start)
        root = self._status(sectors, start)
        nodes: list[dict[Path, tuple[int, int]]] = [{} for _ in range(n)]
        best: list[Path | None] = [() if s == PASSAGE else None for s in root]
        front_b = [b for b in range(n) if root[b] == CONTINUE and max_depth > 0]
        front_paths: list[Path] = [() for _ in front_b]
        front_imgs = start[torch.tensor(front_b, dtype=torch.long, device=dev)]
        bar = tqdm(
            total=max_depth, desc="recursive search", unit="level", disable=progress is False
        )
        try:
            while front_b:
                child_b, child_p, parent, cmds = [], [], [], []
                for j, (b, p) in enumerate(zip(front_b, front_paths, strict=True)):
                    for c in (0, 1):
                        cp = (*p, c)
                        if stop_at_passage and best[b] is not None and not cp < best[b]:
                            continue
                        child_b.append(b)
                        child_p.append(cp)
                        parent.append(j)
                        cmds.append(self.command(len(p), c))
                if not child_b:
                    break
                imgs = front_imgs[torch.tensor(parent, dtype=torch.long, device=dev)]
                cmd_t = torch.tensor(cmds, dtype=torch.float32, device=dev)
                status = np.full(len(child_b), CONTINUE, dtype=np.int8)
                used = np.zeros(len(child_b), dtype=np.int64)
                alive = np.arange(len(child_b))
                for _ in range(self.steps_per_branch):
                    if len(alive) == 0:
                        break
                    idx = torch.from_numpy(alive).to(dev)
                    imgs[idx] = self._step(anticipator, imgs[idx], cmd_t[idx])
                    used[alive] += 1
                    status[alive] = self._status(sectors, imgs[idx])
                    alive = alive[status[alive] == CONTINUE]
                for k, (b, cp) in enumerate(zip(child_b, child_p, strict=True)):
                    nodes[b][cp] = (int(used[k]), int(status[k]))
                    if status[k] == PASSAGE and (best[b] is None or cp < best[b]):
                        best[b] = cp
                keep = [
                    k
                    for k, (b, cp) in enumerate(zip(child_b, child_p, strict=True))
                    if status[k] == CONTINUE
                    and len(cp) < max_depth
                    and not (stop_at_passage and best[b] is not None and not cp < best[b])
                ]
                front_b = [child_b[k] for k in keep]
                front_paths = [child_p[k] for k in keep]
                front_imgs = imgs[torch.tensor(keep, dtype=torch.long, device=dev)]
                bar.update(1)
        finally:
            bar.close()
        return _Tree(nodes=nodes, root_status=root)

    # -- the literal depth-first recursion ------------------------------------------------------
    def _depth_first(self, anticipator: StepModel, images: Any, sectors: Sectors) -> _Tree:
        dev = device_of(anticipator)
        start = _as_tensor(images, dev)
        root = self._status(sectors, start)
        nodes: list[dict[Path, tuple[int, int]]] = [{} for _ in range(len(start))]

        def visit(b: int, image: torch.Tensor, path: Path) -> bool:
            for c in (0, 1):
                cp = (*path, c)
                cmd = torch.tensor([self.command(len(path), c)], dtype=torch.float32, device=dev)
                img, status, used = image, CONTINUE, 0
                for _ in range(self.steps_per_branch):
                    img = _as_tensor(anticipator.step(img, cmd), dev)
                    used += 1
                    status = int(self._status(sectors, img)[0])
                    if status != CONTINUE:
                        break
                nodes[b][cp] = (used, status)
                if status == PASSAGE:
                    return True
                if status == CONTINUE and len(cp) < self.max_depth and visit(b, img, cp):
                    return True
            return False

        for b in range(len(start)):
            if root[b] == CONTINUE and self.max_depth > 0:
                visit(b, start[b : b + 1], ())
        return _Tree(nodes=nodes, root_status=root)

    # -- from a tree to P1's numbers -----------------------------------------------------------
    def _summarise(self, tree: _Tree, max_depth: int) -> SearchResult:
        n = len(tree.nodes)
        verdicts, paths, commands, deepest = [], [], [], []
        steps = np.zeros(n, dtype=np.int64)
        computed = np.zeros(n, dtype=np.int64)
        visited = np.zeros(n, dtype=np.int64)
        for b in range(n):
            inside = {p: v for p, v in tree.nodes[b].items() if len(p) <= max_depth}
            computed[b] = sum(u for u, _ in tree.nodes[b].values())
            if tree.root_status[b] == PASSAGE:
                best: Path | None = ()
            elif tree.root_status[b] == DEAD_END:
                best = None
            else:
                passages = [p for p, (_, s) in inside.items() if s == PASSAGE]
                best = min(passages) if passages else None
            counted = [v for p, v in inside.items() if best is None or p <= best]
            steps[b] = sum(u for u, _ in counted)
            visited[b] = len(counted)
            counted_paths = [p for p in inside if best is None or p <= best]
            depth = max((len(p) for p in counted_paths), default=0)
            first_deep = min((p for p in counted_paths if len(p) == depth), default=())
            deepest.append((first_deep, inside[first_deep][0] if first_deep else 0))
            verdicts.append("passage" if best is not None else "dead_end")
            paths.append(best)
            commands.append(
                None if best is None else self.path_commands(best, inside.get(best, (None,))[0])
            )
        return SearchResult(
            max_depth=max_depth,
            verdicts=verdicts,
            steps=steps,
            computed_steps=computed,
            nodes=visited,
            paths=paths,
            commands=commands,
            deepest=deepest,
        )
