"""P2's sizes per scale: one frozen :class:`P2Config` that every P2 experiment's config extends."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from anticipation.experiments.base import RunContext
from anticipation.experiments.config import ExperimentConfig


@dataclasses.dataclass(frozen=True)
class P2Config(ExperimentConfig):
    """The sizes every P2 experiment shares (one sector model, one goal protocol).

    Attributes:
        scale: the scale these sizes belong to (named in the notes).
        epochs: RPROP epochs of the sector model (P2: 3 000).
        goal_sequences: sequences of goal-directed runs per optimiser (P2 §3.2: 2).
        goal_runs: runs per sequence (P2: 50).
        goal_max_links: the longest chain a goal plan may grow to.
        anneal_max_iter: Carter's ``maxit`` of simulated annealing.
        comparison_seeds: goal seeds pooled for Table 1's optimiser comparison (the first
            seed's runs are the table).
        rotation_positions: random poses of Fig. 13 (P2: 20).
        center_headings: headings tried at the exact centre in Fig. 13.
        fig11_deviations: deviations per test pattern in Fig. 11 (P2: 100).

    The datasets' sizes are the exploration protocols' own per-scale sizes.
    """

    scale: str = "quick"
    epochs: int = 3000
    goal_sequences: int = 2
    goal_runs: int = 6
    goal_max_links: int = 6
    anneal_max_iter: int = 400
    comparison_seeds: int = 4
    rotation_positions: int = 20
    center_headings: int = 8
    fig11_deviations: int = 100

    PER_SCALE: ClassVar[dict[str, dict[str, Any]]] = {
        "tiny": {
            "scale": "tiny",
            "epochs": 100,
            "goal_sequences": 2,
            "goal_runs": 1,
            "goal_max_links": 3,
            "anneal_max_iter": 40,
            "comparison_seeds": 1,
            "rotation_positions": 4,
            "center_headings": 8,
            "fig11_deviations": 20,
        },
        "quick": {
            "scale": "quick",
            "epochs": 3000,
            "goal_sequences": 2,
            "goal_runs": 6,
            "goal_max_links": 6,
            "anneal_max_iter": 400,
            "comparison_seeds": 4,
            "rotation_positions": 20,
            "center_headings": 8,
            "fig11_deviations": 100,
        },
        "paper": {
            "scale": "paper",
            "epochs": 3000,
            "goal_sequences": 2,
            "goal_runs": 50,
            "goal_max_links": 8,
            "anneal_max_iter": 400,
            "comparison_seeds": 8,
            "rotation_positions": 20,
            "center_headings": 12,
            "fig11_deviations": 100,
        },
    }


SIZES: dict[str, dict[str, Any]] = {
    s: {k: v for k, v in kw.items() if k != "scale"} for s, kw in P2Config.PER_SCALE.items()
}
"""The sizes of :class:`P2Config` per scale as plain dicts (for ``anticipation train``'s
recipes); why the quick and paper values are what they are: ``docs/results/p2.md``."""


def config_of(ctx: RunContext, cfg: P2Config | None) -> P2Config:
    """``cfg``, or the sizes of ``ctx.scale`` when ``None``."""
    return P2Config.for_scale(ctx.scale) if cfg is None else cfg


def sizes(ctx: RunContext) -> dict[str, Any]:
    """The sizes of ``ctx.scale`` as a dict (the fields of :class:`P2Config` but ``scale``)."""
    return dict(SIZES[P2Config.for_scale(ctx.scale).scale])


def scale_note(cfg: P2Config | RunContext) -> str:
    """One sentence for an experiment's notes saying which sizes this run used."""
    if isinstance(cfg, RunContext):
        cfg = P2Config.for_scale(cfg.scale)
    blind = (
        " The sector model is trained without the p2-train patterns that have a blind sector "
        "(no obstacle seen, the robot pressed against a brick; _p2_pipeline.seen_patterns)."
    )
    if cfg.scale == "paper":
        return (
            "Paper scale: the paper's sizes (3 000 RPROP epochs on about 5 466 patterns)." + blind
        )
    epochs = "" if cfg.epochs == 3000 else f"{cfg.epochs} RPROP epochs instead of 3 000, "
    return (
        f"Scale {cfg.scale!r}: smaller than the paper (the protocols' {cfg.scale} dataset sizes, "
        f"{epochs}{cfg.goal_sequences}×{cfg.goal_runs} goal runs per method instead of "
        "2×50); numbers are indicative only." + blind
    )
