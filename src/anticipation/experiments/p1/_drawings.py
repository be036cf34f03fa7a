"""Drawings of P1's mental images: P1's annotated style, strips of frames, animated GIFs.

:func:`annotate` draws a retina image as P1's Figs. 9, 12 and 13 show it (obstacles black, the
robot's centre green, the frontal sectors' distances red); :func:`save_strip` lays annotated
images out in rows; :func:`save_gif` / :func:`gif_bytes` are the project's one GIF writer
(0.4 s per frame by default, looping, written atomically), used by every experiment and command
that shows a mental simulation as an animation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SECTOR_BEARINGS_DEG = ((18.0, 54.0), (-18.0, 18.0), (-54.0, -18.0))
"""Bearings (robot's left positive) of the left, front and right sectors (P1 §4.2)."""


def annotate(
    image: np.ndarray,
    center: tuple[float, float],
    sectors: np.ndarray | None = None,
    scale: int = 8,
) -> np.ndarray:
    """An RGB picture of a mental image in P1's style (Figs. 9, 12, 13).

    White background, obstacles black (gray value 1), the robot's centre as a small green
    circle and, when ``sectors`` is given, each frontal sector's distance as a red circle
    segment. The image is shown as the camera sees it (forward up, mirror reversed: the robot's
    left sector is drawn on the image's right).

    Args:
        image: ``(40, 40)`` in [0, 1].
        center: ``(row, col)`` robot centre in retina pixels.
        sectors: ``(3,)`` px distances (left, front, right, robot's view), or ``None``.
        scale: output pixels per retina pixel.

    Returns:
        uint8 ``(40 * scale, 40 * scale, 3)``.
    """
    gray = (255 * (1 - np.clip(np.asarray(image, dtype=np.float64), 0, 1))).astype(np.uint8)
    rgb = np.repeat(np.kron(gray, np.ones((scale, scale), dtype=np.uint8))[..., None], 3, axis=2)
    h, w = rgb.shape[:2]
    cr, cc = (center[0] + 0.5) * scale, (center[1] + 0.5) * scale

    def dot(r: np.ndarray, c: np.ndarray, colour: tuple[int, int, int]) -> None:
        r, c = np.rint(r).astype(int), np.rint(c).astype(int)
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        for dr in (0, 1):
            for dc in (0, 1):
                rr, ccc = np.clip(r[ok] + dr, 0, h - 1), np.clip(c[ok] + dc, 0, w - 1)
                rgb[rr, ccc] = colour

    t = np.linspace(0, 2 * np.pi, 64)
    dot(cr + 1.5 * scale * np.cos(t), cc + 1.5 * scale * np.sin(t), (0, 160, 0))
    if sectors is not None:
        for (lo, hi), d in zip(SECTOR_BEARINGS_DEG, np.asarray(sectors), strict=True):
            b = np.radians(np.linspace(lo, hi, 48))
            dot(cr - d * scale * np.cos(b), cc + d * scale * np.sin(b), (220, 0, 0))
    return rgb


def save_gif(path: Path, frames: list[np.ndarray], seconds_per_frame: float = 0.4) -> None:
    """Write an animated GIF atomically (the report shows mental simulations as GIFs)."""
    from anticipation._atomic import write_bytes_atomic

    write_bytes_atomic(path, gif_bytes(frames, seconds_per_frame))


def gif_bytes(frames: list[np.ndarray], seconds_per_frame: float = 0.4) -> bytes:
    """An animated GIF (looping) of uint8 frames ``(H, W)`` or ``(H, W, 3)``."""
    import imageio.v3 as iio

    return iio.imwrite(
        "<bytes>",
        [np.asarray(f, dtype=np.uint8) for f in frames],
        extension=".gif",
        duration=int(round(1000 * seconds_per_frame)),
        loop=0,
    )


def save_strip(
    path: Path, rows: list[list[np.ndarray]], row_titles: list[str], col_titles=None
) -> None:
    """A grid of annotated images (rows of a figure like P1 Fig. 9 or Fig. 13) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from anticipation._atomic import atomic_path

    n_rows, n_cols = len(rows), max(len(r) for r in rows)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(1.3 * n_cols, 1.45 * n_rows), squeeze=False)
    for i, row in enumerate(rows):
        for j in range(n_cols):
            ax = axes[i, j]
            ax.axis("off")
            if j < len(row):
                ax.imshow(row[j])
                if col_titles is not None:
                    ax.set_title(col_titles[i][j], fontsize=6)
        axes[i, 0].text(
            -0.1, 0.5, row_titles[i], transform=axes[i, 0].transAxes, ha="right", fontsize=7
        )
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def pick_frames(n: int, at_most: int) -> list[int]:
    """Indices of at most ``at_most`` of ``n`` frames, evenly spread, first and last included."""
    if n <= at_most:
        return list(range(n))
    return sorted({int(round(i)) for i in np.linspace(0, n - 1, at_most)})
