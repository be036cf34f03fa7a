"""The report's figures and options (issue 18, "The report").

* P1 Fig. 7's GIF played at 0 ms per frame (``imageio.mimsave(..., duration=0.4)`` is in
  milliseconds with imageio 2.38) and was written non-atomically: every GIF goes through the
  one writer, ``anticipation.experiments.p1.save_gif`` / ``gif_bytes`` (``p1/_drawings.py``).
* P2 Fig. 9's y-axis label was clipped: every text artist must lie inside the figure.
* ``--scheduler HOST:PORT`` (without ``tcp://``) is accepted, as Dask accepts it.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from anticipation.errors import ConfigError
from anticipation.experiments.p1 import gif_bytes, save_gif

SRC = Path(__file__).resolve().parents[2] / "src" / "anticipation"
GIF_WRITER = SRC / "experiments" / "p1" / "_drawings.py"


# ----------------------------------------------------------------------------- GIFs
def test_the_gif_writer_plays_at_the_given_seconds_per_frame_and_loops():
    frames = [np.full((8, 8), v, np.uint8) for v in (0, 128, 255)]
    gif = Image.open(io.BytesIO(gif_bytes(frames, 0.4)))
    durations = []
    for k in range(gif.n_frames):
        gif.seek(k)
        durations.append(gif.info["duration"])
    assert gif.n_frames == 3
    assert durations == [400, 400, 400]  # ms; mimsave(duration=0.4) gave 0
    assert gif.info.get("loop") == 0


def test_save_gif_is_atomic(tmp_path, monkeypatch):
    import os

    path = tmp_path / "a.gif"
    save_gif(path, [np.zeros((4, 4), np.uint8)] * 2)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    with monkeypatch.context() as patch:
        patch.setattr(os, "replace", boom)  # the last step of the atomic write fails
        with pytest.raises(OSError, match="disk full"):
            save_gif(path, [np.full((4, 4), 255, np.uint8)] * 3)
    assert path.read_bytes() == before  # the old file stays whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def test_every_gif_in_src_goes_through_the_one_writer():
    """No module but the writer calls imageio on a GIF (mimsave's duration unit, atomicity)."""
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        if path == GIF_WRITER:
            continue
        text = path.read_text("utf-8")
        for n, line in enumerate(text.splitlines(), 1):
            code = line.split("#", 1)[0]
            if re.search(r"\b(mimsave|mimwrite)\s*\(", code) or (
                re.search(r"\b(imwrite|imsave|imageio\.\w+)\s*\(", code) and ".gif" in text
            ):
                offenders.append(f"{path.relative_to(SRC)}:{n}: {line.strip()}")
    assert offenders == []


# ----------------------------------------------------------------------------- Fig. 9
def _texts_outside(fig) -> list[str]:
    """Drawn text artists whose extent leaves the figure (tick labels beyond the limits skipped)."""
    from matplotlib.text import Text

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    hidden = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            pad = 1e-9 * max(1.0, abs(hi - lo))
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not lo - pad <= tick.get_loc() <= hi + pad:
                    hidden.update({id(tick.label1), id(tick.label2)})
    box = fig.bbox
    out = []
    for text in fig.findobj(Text):
        if not text.get_visible() or not text.get_text().strip() or id(text) in hidden:
            continue
        ext = text.get_window_extent(renderer)
        if (
            ext.x0 < box.x0 - 0.5
            or ext.y0 < box.y0 - 0.5
            or ext.x1 > box.x1 + 0.5
            or (ext.y1 > box.y1 + 0.5)
        ):
            out.append(repr(text.get_text()))
    return out


def test_the_text_check_sees_a_clipped_label():
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.set_ylabel("mean squared distance from start per sector (px²)")  # the old label
    fig.tight_layout()
    assert _texts_outside(fig) == ["'mean squared distance from start per sector (px²)'"]
    plt.close(fig)


@pytest.mark.parametrize("n", [7, 2])
def test_every_text_of_p2_fig9_lies_inside_the_figure(n):
    import matplotlib.pyplot as plt

    from anticipation.experiments.p2 import fig9 as p2_fig9

    ks = np.arange(1, n + 1)
    msd = 40.0 * ks**1.3
    fig = p2_fig9.plot(ks, msd, (41.0, -3.0, 0.99), "P2 Fig. 9 (paper scale, 138 series)")
    assert fig.axes[0].get_ylabel().startswith("mean squared distance")
    assert _texts_outside(fig) == []
    plt.close(fig)


# ----------------------------------------------------------------------------- --scheduler
@pytest.mark.parametrize(
    ("given", "address"),
    [
        ("10.0.0.5:8786", "tcp://10.0.0.5:8786"),
        ("localhost:8786", "tcp://localhost:8786"),
        ("[::1]:8786", "tcp://[::1]:8786"),
        ("tcp://10.0.0.5:8786", "tcp://10.0.0.5:8786"),
        ("tls://scheduler:8786", "tls://scheduler:8786"),
    ],
)
def test_scheduler_addresses_as_dask_reads_them(given, address):
    from anticipation.cli import build_parser
    from anticipation.experiments.driver.reproduce import scheduler_address

    assert scheduler_address(given) == address
    assert build_parser().parse_args(["reproduce", "--scheduler", given]).scheduler == address


@pytest.mark.parametrize("bad", ["10.0.0.5", "host:0", "host:65536", "tcp://", "a b:1"])
def test_bad_scheduler_addresses_are_refused(bad, capsys):
    from anticipation.cli import build_parser
    from anticipation.experiments.driver.reproduce import scheduler_address

    with pytest.raises(ConfigError, match=r"HOST:PORT or tcp://HOST:PORT \(port 1-65535\)"):
        scheduler_address(bad)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["reproduce", "--scheduler", bad])
    assert "argument --scheduler: a Dask scheduler address HOST:PORT" in capsys.readouterr().err


def test_reproduce_passes_the_completed_address_to_dask(tmp_path, monkeypatch):
    from anticipation.experiments.driver import reproduce as R

    seen = []

    def fake_open_executor(workers, scheduler):
        seen.append(scheduler)
        raise RuntimeError("stop before connecting")

    monkeypatch.setattr(R, "open_executor", fake_open_executor)
    with pytest.raises(RuntimeError, match="stop before connecting"):
        R.reproduce(tmp_path, scale="tiny", scheduler="127.0.0.1:8786", experiments={})
    assert seen == ["tcp://127.0.0.1:8786"]
