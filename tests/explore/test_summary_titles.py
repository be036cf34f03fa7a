"""The dataset summary figure: titles that say what the data is, drawn whole inside the figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from anticipation.explore.dataset import Dataset, new_metadata  # noqa: E402
from anticipation.explore.summary import build_summary_figure, figure_title  # noqa: E402


def _dataset(metadata: dict) -> Dataset:
    g = np.random.default_rng(0)
    commands = np.array([[0, 0], [20, 20], [20, 20], [-40, 20], [0, 0], [60, -60]], np.float32)
    return Dataset(
        frames=g.random((7, 40, 40), dtype=np.float32),
        frame_pose=np.zeros((7, 3)),
        src=np.array([0, 0, 1, 3, 4, 4], np.int64),  # zero-velocity patterns: src == dst
        dst=np.array([0, 1, 2, 4, 4, 5], np.int64),
        commands=commands,
        executed=commands.copy(),
        sequence=np.array([0, 0, 0, 1, 1, 1], np.int64),
        step=np.array([0, 1, 2, 0, 1, 2], np.int64),
        metadata=metadata,
    )


def _texts_outside(fig) -> list[str]:
    """Every title (axes and figure) whose drawn extent leaves the figure."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    texts = [fig._suptitle] if fig._suptitle is not None else []
    texts += [ax.title for ax in fig.axes]
    out = []
    for text in texts:
        ext = text.get_window_extent(renderer)
        if text.get_text() and (ext.x0 < box.x0 - 1 or ext.x1 > box.x1 + 1 or ext.y1 > box.y1 + 1):
            out.append(text.get_text())
    return out


@pytest.mark.parametrize(
    "metadata",
    [
        new_metadata("p2-train", 3, params={"scale": "paper"}),
        new_metadata(
            "import-bag",
            None,
            source={"bag": "/recordings/a rather long recording name 2026-12-17.bag"},
        ),
    ],
)
def test_titles_are_drawn_whole_and_name_the_zero_velocity_share(metadata):
    fig = build_summary_figure(_dataset(metadata))
    try:
        assert _texts_outside(fig) == []
        velocity = fig.axes[0].get_title()
        assert "zero-velocity patterns (left out): 33.3%" in velocity  # 2 of 6, with its "%"
    finally:
        plt.close(fig)


def test_an_imported_recording_is_titled_by_its_bag_not_by_scale_and_seed():
    meta = new_metadata("import-bag", None, source={"bag": "/x/run3.bag", "image_topic": "/omni"})
    assert figure_title(meta) == "imported from run3.bag (image topic /omni)"
    assert "None" not in figure_title(meta) and "?" not in figure_title(meta)
    assert figure_title(new_metadata("p1", 0, params={"scale": "quick"})) == (
        "p1 (quick scale, seed 0)"
    )
