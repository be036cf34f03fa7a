"""Stages an experiment declares it needs, so that ``reproduce`` can build them ahead, in parallel.

An experiment gets its data and models from pipeline functions such as
``p1._pipeline.p1_forward(ctx, run)``, each a cached stage (``ctx.artifact``). Called from the
experiment, every stage is built in the one process that runs it, one after the other, while the
other cores wait. An experiment that also declares *which* stages it will ask for (its
``Experiment.stages``: ``ctx -> [StageTask, ...]``) lets the driver
(:mod:`~anticipation.experiments.driver.schedule`) build them on the run's workers first, each
stage as soon as the stages it reads are built (:attr:`StageTask.after`), several at a time and
beside other experiments. The experiment then finds them in the cache. Results do not change:
a stage's key and seed come from its parameters, never from where or when it was built.

A declaration is an optimisation, not a contract the experiment depends on: a stage it asks
for and did not declare is built when asked, as before; a declared stage it never asks for is
work done for nothing (``tests/e2e/test_reproduce_tiny.py`` checks that the
declarations of the shipped experiments name exactly the training stages they use).

Example:
    >>> from anticipation.experiments.p1 import _pipeline as pipe
    >>> data = StageTask(pipe.p1_dataset)
    >>> fwd = StageTask(pipe.p1_forward, (0, "p1"), after=(data,))
    >>> [t.label for t in closure([fwd])]
    ['p1_dataset()', "p1_forward(0, 'p1')"]
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

__all__ = ["StageTask", "closure"]


@dataclass(frozen=True)
class StageTask:
    """One cached stage to build: ``build(ctx, *args)``, after the stages in ``after``.

    Attributes:
        build: a module-level pipeline function ``(ctx, *args) -> path`` that builds its stage
            through ``ctx.artifact`` (it may be sent to another process, so no lambdas).
        args: its further arguments (hashable, picklable).
        after: the stages whose files this one reads; the driver builds it only when they are
            built (it would otherwise wait for their lock, holding a worker idle).
    """

    build: Callable[..., Any]
    args: tuple[Any, ...] = ()
    after: tuple[StageTask, ...] = ()

    @property
    def label(self) -> str:
        """``name(args)``, for progress lines and errors."""
        return f"{self.build.__name__}({', '.join(repr(a) for a in self.args)})"


def closure(tasks: Iterable[StageTask]) -> list[StageTask]:
    """``tasks`` and everything they depend on, each once, every task after its ``after``."""
    out: list[StageTask] = []
    seen: set[StageTask] = set()

    def visit(task: StageTask) -> None:
        if task in seen:
            return
        seen.add(task)
        for dep in task.after:
            visit(dep)
        out.append(task)

    for task in tasks:
        visit(task)
    return out
