"""Summary figure of a dataset: velocity distribution (P2 Fig. 4), sample frames, sequence lengths.

P2 Fig. 4 shows how often each pair ``(v_L, v_R)`` occurred in the training data as a grey-level
image (0 black .. 200 white); "the velocities were roughly evenly distributed". The same plot of
a collected dataset is the first check that a protocol explored as the paper describes.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from anticipation._atomic import atomic_path
from anticipation.explore.dataset import Dataset


def velocity_histogram(ds: Dataset, step_mm_s: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """Counts of the commanded pairs on the 20 mm/s grid, zero-velocity patterns left out.

    Returns:
        ``(counts, speeds)``: int ``(K, K)`` with ``counts[r, c]`` the patterns with
        ``v_R = speeds[r]`` and ``v_L = speeds[c]``, and the grid ``speeds`` (mm/s, ``(K,)``).
    """
    moving = ds.commands[~ds.is_zero_velocity]
    top = max(60.0, float(np.abs(moving).max()) if moving.size else 60.0)
    k = int(round(top / step_mm_s))
    speeds = step_mm_s * np.arange(-k, k + 1)
    idx = np.clip(np.round(moving / step_mm_s).astype(int) + k, 0, 2 * k)
    counts = np.zeros((2 * k + 1, 2 * k + 1), dtype=np.int64)
    np.add.at(counts, (idx[:, 1], idx[:, 0]), 1)
    return counts, speeds


def sequence_lengths(ds: Dataset) -> np.ndarray:
    """Moving patterns per sequence, int ``(S,)`` (sequences with only a zero pattern give 0)."""
    seqs, inverse = np.unique(ds.sequence, return_inverse=True)
    moving = (~ds.is_zero_velocity).astype(np.int64)
    return np.bincount(inverse, weights=moving, minlength=seqs.size).astype(np.int64)


def figure_title(metadata: dict) -> str:
    """What the dataset is, for the summary figure's title.

    The protocol, scale and seed of a collected dataset, or the recording's file name and image
    topic of an imported one (which has neither scale nor seed).

    Example:
        >>> figure_title({"protocol": "p1", "seed": 0, "params": {"scale": "quick"}})
        'p1 (quick scale, seed 0)'
        >>> figure_title({"protocol": "import-bag", "seed": None,
        ...               "source": {"bag": "/data/run 3.bag", "image_topic": "/omni"}})
        'imported from run 3.bag (image topic /omni)'
    """
    protocol = metadata.get("protocol")
    source = metadata.get("source") or {}
    if protocol == "import-bag" or "bag" in source:
        name = Path(str(source.get("bag", "?"))).name
        topic = source.get("image_topic")
        return f"imported from {name}" + (f" (image topic {topic})" if topic else "")
    parts = []
    scale = (metadata.get("params") or {}).get("scale")
    if scale:
        parts.append(f"{scale} scale")
    if metadata.get("seed") is not None:
        parts.append(f"seed {metadata['seed']}")
    return f"{protocol}" + (f" ({', '.join(parts)})" if parts else "")


def summary_figure(ds: Dataset, out_path: str | os.PathLike, *, n_samples: int = 6) -> Path:
    """Write the summary figure (PNG, atomically) and return its path.

    Panels: the velocity distribution as in P2 Fig. 4 (grey levels from 0 = black to the
    maximum count = white, counts printed), sample frames (retina images; or the ten sector
    distances as polar plots), and the histogram of moving patterns per sequence, with the
    zero-velocity share in the title.

    Args:
        ds: the dataset.
        out_path: the PNG file.
        n_samples: how many sample frames to show, evenly spaced through the run.
    """
    import matplotlib.pyplot as plt

    fig = build_summary_figure(ds, n_samples=n_samples)
    out_path = Path(out_path)
    with atomic_path(out_path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return out_path


def build_summary_figure(ds: Dataset, *, n_samples: int = 6):
    """The summary figure of :func:`summary_figure` as a matplotlib figure (not yet saved)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    counts, speeds = velocity_histogram(ds)
    lengths = sequence_lengths(ds)
    zero_share = float(ds.is_zero_velocity.mean()) if ds.n_patterns else 0.0
    fig = plt.figure(figsize=(13, 7.5), constrained_layout=True)
    grid = fig.add_gridspec(2, n_samples)
    ax = fig.add_subplot(grid[0, : n_samples // 2])
    im = ax.imshow(counts, cmap="gray", origin="lower", vmin=0, vmax=max(int(counts.max()), 1))
    ax.set_xticks(range(speeds.size), [f"{s:g}" for s in speeds])
    ax.set_yticks(range(speeds.size), [f"{s:g}" for s in speeds])
    ax.set_xlabel("$v_L$ (mm/s)")
    ax.set_ylabel("$v_R$ (mm/s)")
    for r in range(counts.shape[0]):
        for c in range(counts.shape[1]):
            shade = "black" if counts[r, c] > 0.6 * counts.max() else "white"
            ax.text(c, r, str(counts[r, c]), ha="center", va="center", fontsize=7, color=shade)
    fig.colorbar(im, ax=ax, label="patterns")
    moving = counts[counts > 0]
    spread = f"min {moving.min()}, max {moving.max()}" if moving.size else "none"
    ax.set_title(
        f"velocity distribution of the moving patterns (cf. P2 Fig. 4)\nnonzero cells: "
        f"{spread}; zero-velocity patterns (left out): {zero_share:.1%}",
        fontsize=10,
    )
    ax = fig.add_subplot(grid[0, n_samples // 2 :])
    bins = np.arange(lengths.max() + 2) - 0.5 if lengths.size else 1
    ax.hist(lengths, bins=bins, color="0.3", rwidth=0.8)
    ax.set_xlabel("moving patterns per sequence")
    ax.set_ylabel("sequences")
    ax.set_title(
        f"{ds.n_patterns} patterns in {np.unique(ds.sequence).size} sequences with patterns\n"
        f"zero-velocity share {zero_share:.1%}",
        fontsize=10,
    )
    picks = np.linspace(0, ds.n_frames - 1, n_samples).round().astype(int) if ds.n_frames else []
    for j, f in enumerate(picks):
        if ds.kind == "retina":
            ax = fig.add_subplot(grid[1, j])
            ax.imshow(ds.frames[f], cmap="gray_r", vmin=0, vmax=1)
            ax.set_xticks([])
            ax.set_yticks([])
        else:
            ax = fig.add_subplot(grid[1, j], projection="polar")
            theta = np.radians(-36.0 * np.arange(11)) + np.pi / 2
            ax.plot(theta, np.append(ds.frames[f], ds.frames[f][0]), "k.-")
            ax.set_xticks([])
        ax.set_title(f"frame {f}", fontsize=8)
    fig.suptitle(figure_title(ds.metadata))
    return fig
