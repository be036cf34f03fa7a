"""The ``p3 track`` episode figure: title naming the scenario, legends, evasion phase shaded."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from anticipation.cli._p3_plot import _spans, episode_figure  # noqa: E402


def _log(n: int = 40) -> dict:
    g = np.random.default_rng(0)
    e_obs = g.random(n)
    e_obs[10:14] = np.nan  # the cup not seen for four steps
    return {
        "e_obs": e_obs,
        "e_true": g.random(n),
        "joints": g.random((n, 2)),
        "c_opt": g.integers(0, 3, n),
    }


def test_spans_finds_every_run_of_true():
    mask = np.array([0, 1, 1, 0, 0, 1, 0, 1], bool)
    assert _spans(mask) == [(1, 3), (5, 6), (7, 8)]
    assert _spans(np.zeros(3, bool)) == []


def test_the_switch_episode_marks_evasion_and_the_unseen_cup():
    schedule = [-1.0] * 15 + [1.0] * 10 + [-1.0] * 15
    fig = episode_figure(_log(), "switch", "predict", schedule)
    try:
        assert "switch" in fig._suptitle.get_text() and "Fig. 8" in fig._suptitle.get_text()
        for ax in fig.axes:
            labels = ax.get_legend_handles_labels()[1]
            assert "evasion (a_s = 1)" in labels
            (span,) = [p for p in ax.patches if p.get_label() == "evasion (a_s = 1)"]
            x0, x1 = span.get_x(), span.get_x() + span.get_width()
            assert (x0, x1) == (14.5, 24.5)
        labels = fig.axes[0].get_legend_handles_labels()[1]
        assert {"cup not seen", "observed visual error", "true visual error"} <= set(labels)
        assert {"pan (yaw)", "tilt (pitch)"} <= set(fig.axes[1].get_legend_handles_labels()[1])
    finally:
        plt.close(fig)


def test_a_tracking_episode_has_no_evasion_span():
    fig = episode_figure(_log(), "jumps", "predict", None)
    try:
        assert all("evasion" not in " ".join(ax.get_legend_handles_labels()[1]) for ax in fig.axes)
    finally:
        plt.close(fig)
