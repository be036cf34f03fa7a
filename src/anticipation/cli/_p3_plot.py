"""The figure of one ``p3 track`` episode: errors, joints and the selector, phases marked.

Kept apart from the command so that the figure can be tested without running an episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

SCENARIO_TITLES = {
    "jumps": "the cup jumps; the head follows (P3 Figs. 4-6)",
    "occlusion": "the cup moves behind a sheet (P3 Fig. 7)",
    "switch": "the task switches from tracking to evasion and back (P3 Fig. 8)",
}
"""What each scenario shows, for the figure's title."""


def _spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` of every run of ``True`` in ``mask`` (stop exclusive)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def episode_figure(
    log: dict[str, Any], scenario: str, mode: str, schedule: list[float] | None = None
) -> Any:
    """The three-panel figure of an episode (matplotlib figure, not yet saved).

    Panels: observed and true visual error, the two joint angles, and the selector's chosen
    option ``c_opt``; steps where the task asks for evasion (``a_s = 1`` in ``schedule``) are
    shaded in every panel, and steps where the cup was not seen are shaded in the error panel.

    Args:
        log: the episode log of :func:`anticipation.experiments.p3.run_episode`.
        scenario: ``jumps``, ``occlusion`` or ``switch``.
        mode: the action-selection mode the episode ran with.
        schedule: the task signal per step (``None``: tracking throughout).
    """
    from anticipation.experiments.p3 import pyplot

    plt = pyplot()
    e_obs = np.asarray(log["e_obs"], dtype=float)
    n = e_obs.size
    t = np.arange(n)
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    evasion = _spans(np.asarray(schedule[:n]) > 0) if schedule is not None else []
    for ax in axes:
        for k, (a, b) in enumerate(evasion):
            ax.axvspan(
                a - 0.5,
                b - 0.5,
                color="tab:orange",
                alpha=0.15,
                label="evasion (a_s = 1)" if k == 0 else None,
            )
    for k, (a, b) in enumerate(_spans(np.isnan(e_obs))):
        axes[0].axvspan(
            a - 0.5, b - 0.5, color="0.6", alpha=0.25, label="cup not seen" if k == 0 else None
        )
    axes[0].plot(t, e_obs, "b-", label="observed visual error")
    axes[0].plot(t, np.asarray(log["e_true"], dtype=float), "k:", label="true visual error")
    axes[0].set_ylabel("visual error")
    joints = np.asarray(log["joints"], dtype=float)
    for j, name in enumerate(("pan (yaw)", "tilt (pitch)")[: joints.shape[1]]):
        axes[1].plot(t, joints[:, j], label=name)
    axes[1].set_ylabel("joints (normalised)")
    axes[2].step(t, np.asarray(log["c_opt"]), where="post", color="m", label="chosen c_opt")
    axes[2].set_ylabel("c_opt")
    axes[2].set_xlabel("time step (1/7 s)")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(
        f"p3 track, {scenario}: {SCENARIO_TITLES.get(scenario, scenario)}\nmode {mode}, {n} steps",
        fontsize=10,
    )
    fig.tight_layout()
    return fig
