"""Figures of P1's dead-end judgments: Figs. 12-13 (avoidance), 15 (versus q), 16-17 (search)."""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipation.experiments.base import Figure, RunContext
from anticipation.experiments.p1._drawings import annotate, pick_frames, save_gif, save_strip


def avoidance_figures(
    ctx: RunContext, scenes: Any, tr: Any, out: dict[str, Any], animated_setup: int
) -> list[Figure]:
    """P1 Fig. 13 (the final mental images of every setup) and Fig. 12 (one simulation).

    Args:
        ctx: the run context (where the figures go).
        scenes: the observed setups (``SceneImages``; labels mark the verdicts right or wrong).
        tr: the training run shown.
        out: its :func:`~anticipation.experiments.p1._judgments.run_plan_task` output.
        animated_setup: the setup (1-based) of Fig. 12.
    """
    labels = scenes.labels
    center = scenes.center
    finals = [
        annotate(seq[-1], center, sec[-1])
        for seq, sec in zip(out["images"], out["sectors"], strict=True)
    ]
    n_ok = sum(v == lab for v, lab in zip(out["verdicts"], labels, strict=True))
    titles = [
        f"{k + 1}: {(v or 'undecided').replace('_', ' ')} ({'ok' if v == lab else 'wrong'})"
        for k, (v, lab) in enumerate(zip(out["verdicts"], labels, strict=True))
    ]
    per_row = 4
    rows = [finals[i : i + per_row] for i in range(0, len(finals), per_row)]
    trows = [titles[i : i + per_row] for i in range(0, len(titles), per_row)]
    png, rel_png = ctx.figure_path("p1_fig13_final_images.png")
    save_strip(png, rows, [""] * len(rows), trows)
    figs = [
        Figure(
            rel_png,
            "P1 Fig. 13: final mental images of the simulated obstacle avoidance for the 16 "
            f"setups; the paper's run classified all 16 correctly, this run ({tr.label}, the "
            f"best of this scale's) {n_ok} of {len(finals)}. Green: robot centre; red: the "
            "three frontal sector distances.",
        )
    ]
    k = min(animated_setup, len(finals)) - 1
    frames = [
        annotate(im, center, s) for im, s in zip(out["images"][k], out["sectors"][k], strict=True)
    ]
    gif, rel_gif = ctx.figure_path("p1_fig12_avoidance.gif")
    save_gif(gif, frames)
    cmds = out["commands"][k]
    shown = pick_frames(len(frames), 24)
    labels = [
        f"{j}: ({cmds[j][0]:g}, {cmds[j][1]:g})" if j < len(cmds) else f"{j}: stop" for j in shown
    ]
    strip, rel_strip = ctx.figure_path("p1_fig12_avoidance.png")
    save_strip(
        strip,
        [[frames[j] for j in shown[i : i + 8]] for i in range(0, len(shown), 8)],
        [""] * ((len(shown) + 7) // 8),
        [labels[i : i + 8] for i in range(0, len(shown), 8)],
    )
    verdict = out["verdicts"][k] or "undecided"
    figs += [
        Figure(
            rel_gif,
            f"P1 Fig. 12: the simulated obstacle avoidance of setup {k + 1} as an animation "
            f"(training run {tr.label}); verdict {verdict}, {len(frames) - 1} prediction steps.",
        ),
        Figure(
            rel_strip,
            f"P1 Fig. 12: the same simulation frame by frame, with the command chosen from each "
            f"mental image (mm/s); setup {k + 1}, verdict {verdict}.",
        ),
    ]
    return figs


def q_sweep_figure(ctx: RunContext, qs: list[int], values: dict) -> Figure:
    """P1 Fig. 15: errors over the dead ends and passages versus q (mean, min/max over runs).

    ``values``: ``{"dead_end"|"passage": {"mean"|"min"|"max": [per q]}, "p1_literal": ...}``,
    optionally ``"novelty_gate"`` (the same form: a dotted line).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(7, 2.8), sharey=True)
    for ax, cls, title in zip(
        axes, ("dead_end", "passage"), ("dead ends", "passages"), strict=True
    ):
        m = np.array(values[cls]["mean"])
        ax.errorbar(
            qs,
            m,
            yerr=[m - np.array(values[cls]["min"]), np.array(values[cls]["max"]) - m],
            fmt="o-",
            ms=3,
            capsize=2,
            label="measured prediction noise s²",
        )
        ax.plot(qs, values["p1_literal"][cls]["mean"], "s--", ms=3, label="s² = 0 (P1 literally)")
        if "novelty_gate" in values:  # beyond P1: the same denoisers with the novelty gate
            gated = values["novelty_gate"][cls]["mean"]
            ax.plot(qs, gated, "^:", ms=3, label="novelty-gated (beyond P1)")
        ax.set_title(title)
        ax.set_xlabel("q (principal components)")
    axes[0].set_ylabel("classification errors (of 8)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p1_fig15_errors_vs_q.png", dpi=110)
    return Figure(
        rel,
        "P1 Fig. 15: classification errors over the dead ends (left) and passages (right) versus "
        "q; mean over training runs, bars min/max; dashed: the same with P1's unit choice "
        "taken literally (s² = 0); dotted: with the denoiser's novelty gate (beyond P1). P1: "
        "good for q = 1..5, dead ends lost at q = 0, passages lost at large q.",
    )


def depth_figure(ctx: RunContext, depths: list[int], err_stats: dict, step_stats: dict) -> Figure:
    """P1 Fig. 16: errors and depth-first steps over the 16 setups versus the maximum depth.

    ``err_stats``, ``step_stats``: ``{"mean"|"min"|"max": [per depth]}`` over training runs.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(7.5, 2.8))
    m = np.array(err_stats["mean"])
    a.errorbar(
        depths,
        m,
        yerr=[m - np.array(err_stats["min"]), np.array(err_stats["max"]) - m],
        fmt="o-",
        ms=3,
        capsize=2,
    )
    a.axhline(1.0, ls=":", color="k", lw=0.8)
    a.set_xlabel("maximum search depth")
    a.set_ylabel("errors over 16 setups")
    s = np.array(step_stats["mean"])
    b.errorbar(
        depths,
        s,
        yerr=[s - np.array(step_stats["min"]), np.array(step_stats["max"]) - s],
        fmt="o-",
        ms=3,
        capsize=2,
    )
    b.set_yscale("log")
    b.set_xlabel("maximum search depth")
    b.set_ylabel("prediction steps, 16 setups")
    fig.tight_layout()
    rel = ctx.save_figure(fig, "p1_fig16_errors_vs_depth.png", dpi=110)
    return Figure(
        rel,
        "P1 Fig. 16: classification errors over the 16 setups versus the maximum search depth "
        "(left; mean over training runs, bars min/max; P1: < 1.0 for depths 9-12) and the "
        "depth-first prediction steps (right; P1: 8001 at depth 10).",
    )


def search_figures(
    ctx: RunContext, scenes: Any, out: dict[str, Any], tr: Any, k: int, depth: int
) -> list[Figure]:
    """P1 Fig. 17: the replayed search path of setup ``k + 1`` at ``depth``, GIF and strip.

    ``out``: the training run's :func:`~anticipation.experiments.p1._judgments.run_search_task`
    output with its ``replay``.
    """
    rep = out["replay"]
    frames = [
        annotate(im, scenes.center, s) for im, s in zip(rep["images"], rep["sectors"], strict=True)
    ]
    verdict = out["depths"][depth]["verdicts"][k]
    gif, rel_gif = ctx.figure_path("p1_fig17_search.gif")
    save_gif(gif, frames)
    png, rel_png = ctx.figure_path("p1_fig17_search.png")
    shown = pick_frames(len(frames), 30)
    save_strip(
        png,
        [[frames[j] for j in shown[i : i + 10]] for i in range(0, len(shown), 10)],
        [""] * ((len(shown) + 9) // 10),
        [[f"step {j}" for j in shown[i : i + 10]] for i in range(0, len(shown), 10)],
    )
    what = "the path that found the exit" if verdict == "passage" else "the deepest path tried"
    return [
        Figure(
            rel_gif,
            f"P1 Fig. 17: recursive search at maximum depth {depth}, setup {k + 1} (training run "
            f"{tr.label}): {what}; verdict {verdict.replace('_', ' ')}.",
        ),
        Figure(rel_png, f"P1 Fig. 17 frame by frame ({len(frames) - 1} prediction steps)."),
    ]
