"""Fused CPU kernels for one anticipation step of a few images (issue 17), compiled by Numba.

One step of P1's anticipator on one image (Eq. 1's 1 600 per-pixel perceptrons, then the patch
denoiser's 100 tiles) reads about 22 MB of weights and does about 8 MFLOP: it is bound by memory
bandwidth, and through torch it ran at 3 × that bound, most of it in some 40 small operations
between the two batched matrix products (a gather of 1 600 × 123 inputs, the sigmoid, the
output layer, the scatter, and the denoiser's distances, argmin and projection, each a separate
pass over memory with its dispatch cost). The kernels here do each model's step in one pass,
every weight read once, the small intermediate values kept in registers and L1:

* :func:`pixel_mlp_images`: for each active pixel, gather its inputs (padded to
  :data:`SIMD_FLOATS`), the hidden units (sigmoid) and the output, for each of B images,
  written straight into the images (``PixelForwardModel.predict``);
* :func:`transport_images`: for each active pixel, the transport model's window sum, its
  appearance source and reaction, per distinct command (``TransportForwardModel.predict``);
* :func:`denoise_images`: for each tile, the patch (zero outside the image), every unit's
  line-6 distance from one pass over the packed matrix, the argmin, the projection onto the
  best unit's subspace, the blank test, the novelty gate and the background
  (``PatchDenoiser._transform_chunk``), written straight into the output images.

They compute the same functions as the torch paths, with the same float32 arithmetic in another
order of summation (tests compare them to rounding). Which path runs is
:func:`use_fused` (``$ANTICIPATION_KERNELS``: ``auto``, the default, takes the kernels when
Numba imports; ``torch`` always takes the torch paths; ``numba`` requires them). They run on
the CPU only, and only for small batches (a batch of hundreds is a GEMM, which torch's BLAS
does better): ``FUSED_MAX_BATCH``.

Threads: the kernels follow ``torch.get_num_threads()`` (the project's ``--threads``). With one
thread (the project's default) a serial build runs, without any threading layer; with more a
``prange`` build over spans of pixels or over tiles. Each pixel's or tile's sums are done in
one order whatever thread runs them, so every thread count above one gives the same numbers,
and one thread the serial build's, which may differ from them in the last bits (the two
builds are compiled apart and may vectorise a sum differently), as torch's own kernels do
between thread counts. The parallel build is taken only from the main
thread (Numba's default threading layer must not be entered from two threads at once).
Compiled code is cached on disk (``cache=True``), so a process pays the compilation (a few
seconds) only the first time on a machine.
"""

from __future__ import annotations

import os
import threading
from functools import lru_cache
from typing import Any

import numpy as np

from anticipation.errors import ConfigError

KERNELS_ENV = "ANTICIPATION_KERNELS"
"""Environment variable choosing the CPU path: ``auto`` (default), ``torch`` or ``numba``."""

KERNEL_CHOICES = ("auto", "torch", "numba")

FUSED_MAX_BATCH = 16
"""Largest batch the fused kernels take. Measured with P1's sizes (2026-12-18 17:20, 2-core AVX2
EPYC, the best of 5 × 3 calls; Eq. 1 and denoiser weights random, the transport model's random
fitted state of the tests, three distinct commands): fused / torch time for Eq. 1, the
transport model and the denoiser at 1, 2, 4, 8, 16 and 32 images, one thread: 0.75, 0.61,
0.66, 0.72, 0.88, 1.20 / 0.49, 0.38, 0.44, 0.61, 0.77, 1.02 / 0.54, 0.57, 0.47, 0.61, 0.74,
0.82; two threads: 0.75, 0.55, 0.68, 0.69, 0.54, 0.84 / 0.48, 0.47, 0.44, 0.50, 0.72, 0.97 /
0.49, 0.48, 0.51, 0.61, 0.68, 0.78. From 32 images the batched matrix products of the torch
paths share each weight's read better (Eq. 1 at one thread 1.20, at 64 images 1.53)."""


def kernel_choice() -> str:
    """``$ANTICIPATION_KERNELS`` checked against :data:`KERNEL_CHOICES` (empty: ``auto``)."""
    value = os.environ.get(KERNELS_ENV, "").strip().lower() or "auto"
    if value not in KERNEL_CHOICES:
        raise ConfigError(f"${KERNELS_ENV}: {value!r}; allowed: {', '.join(KERNEL_CHOICES)}")
    return value


@lru_cache(maxsize=1)
def numba_available() -> bool:
    """Whether Numba imports in this environment."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def use_fused(device: Any, batch: int) -> bool:
    """Whether a step of ``batch`` images on ``device`` takes the fused kernels.

    Raises:
        ConfigError: ``$ANTICIPATION_KERNELS=numba`` where Numba does not import, or a value
            outside :data:`KERNEL_CHOICES`.
    """
    choice = kernel_choice()
    if choice == "torch" or getattr(device, "type", str(device)) != "cpu":
        return False
    if not numba_available():
        if choice == "numba":
            raise ConfigError(
                f"${KERNELS_ENV}=numba but Numba does not import here; install numba or set "
                f"{KERNELS_ENV} to auto or torch"
            )
        return False
    return 1 <= batch <= FUSED_MAX_BATCH


def _threads() -> int:
    """Threads for this call: torch's intra-op count, 1 off the main thread."""
    import numba
    import torch

    global _numba_threads
    if threading.current_thread() is not threading.main_thread():
        return 1
    n = max(1, min(int(torch.get_num_threads()), int(numba.config.NUMBA_NUM_THREADS)))
    if n > 1 and n != _numba_threads:
        numba.set_num_threads(n)
        _numba_threads = n
    return n


_numba_threads = 0
"""The count last given to ``numba.set_num_threads`` (from the main thread only)."""


SIMD_FLOATS = 32
"""Inputs per pixel are padded to a multiple of this (4 AVX2 registers of 8 floats, what the
compiled dot product takes per iteration), so that no pixel's sum ends in a scalar tail: 123
inputs become 128, 15 % faster at one thread for 4 % more weight bytes."""


def padded_pixel_mlp(
    weights: list[np.ndarray], index: np.ndarray, zero_column: int
) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Eq. 1's weights and input index padded to :data:`SIMD_FLOATS` inputs per pixel.

    The padding inputs read ``zero_column`` (the input matrix's constant 0) with weight 0, so
    every hidden unit's sum is unchanged.

    Args:
        weights: ``w_in, b_in, w_out, b_out``, ``(P, H, n_in)``, ``(P, H)``, ``(P, H)``, ``(P,)``.
        index: ``(P, n_in)`` columns of each pixel's inputs.
        zero_column: the column holding 0.

    Returns:
        ``((w_in padded, b_in, w_out, b_out), index padded)``, C-contiguous float32 / int64.
    """
    w_in = weights[0]
    n_p, h_n, n_in = w_in.shape
    width = -(-n_in // SIMD_FLOATS) * SIMD_FLOATS
    w_pad = np.zeros((n_p, h_n, width), np.float32)
    w_pad[:, :, :n_in] = w_in
    i_pad = np.full((n_p, width), zero_column, np.int64)
    i_pad[:, :n_in] = index
    rest = tuple(np.ascontiguousarray(w, dtype=np.float32) for w in weights[1:])
    return (w_pad, *rest), i_pad


def _inputs_and_outputs(
    images: np.ndarray, constant: np.ndarray, extra: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' input rows ``[pixels, 0, extra]`` and output images filled with ``constant``.

    Column N (after the N pixels) is the 0 that window sources outside the image read.
    """
    b, n = images.shape
    width = 0 if extra is None else extra.shape[1]
    rows = np.empty((b, n + 1 + width), np.float32)
    rows[:, :n] = images
    rows[:, n] = 0.0
    if extra is not None:
        rows[:, n + 1 :] = extra
    out = np.empty((b, n), np.float32)
    out[:] = constant
    return rows, out


def pixel_mlp_images(
    images: np.ndarray,
    commands: np.ndarray,
    speed_scale: float,
    weights: tuple[np.ndarray, ...],
    index: np.ndarray,
    pixels: np.ndarray,
    constant: np.ndarray,
) -> np.ndarray:
    """Eq. 1's next images of B (image, command) pairs.

    Args:
        images: ``(B, N)`` float32, N pixels.
        commands: ``(B, 2)`` float32 wheel speeds, mm/s.
        speed_scale: the model's inputs are ``commands / speed_scale``.
        weights: ``w_in, b_in, w_out, b_out`` of the P active pixels, ``(P, H, n_in)``,
            ``(P, H)``, ``(P, H)``, ``(P,)`` float32 (:func:`padded_pixel_mlp`).
        index: ``(P, n_in)`` int64 columns of each pixel's inputs in ``[pixels, 0, v_L, v_R]``.
        pixels: ``(P,)`` int64 active pixels.
        constant: ``(N,)`` float32, the value of every other pixel.

    Returns:
        ``(B, N)`` float32.
    """
    from anticipation.models import _numba_kernels as nk

    cols, out = _inputs_and_outputs(images, constant, commands / np.float32(speed_scale))
    threads = _threads()
    if threads > 1:
        nk.pixel_mlp_parallel(cols, index, pixels, *weights, out, 4 * threads)
    else:
        nk.pixel_mlp_serial(cols, index, pixels, *weights, out)
    return out


def transport_images(
    images: np.ndarray,
    groups: list[tuple[np.ndarray, np.ndarray]],
    index: np.ndarray,
    pixels: np.ndarray,
    appearance: np.ndarray,
    rho: np.ndarray,
    constant: np.ndarray,
) -> np.ndarray:
    """The transport model's next images of B images, grouped by command.

    Args:
        images: ``(B, N)`` float32.
        groups: per distinct command, ``(rows, w)``: the int64 rows of ``images`` it moves and
            its source weights ``(P, S)`` float32 (window sources, then the appearance source
            when the model has one).
        index: ``(P, K)`` int64 window sources of each active pixel (N: outside the image).
        pixels: ``(P,)`` int64 active pixels.
        appearance: ``(P,)`` float32 appearance values.
        rho: ``(P,)`` float32 reaction strengths.
        constant: ``(N,)`` float32, the value of every other pixel.

    Returns:
        ``(B, N)`` float32.
    """
    from anticipation.models import _numba_kernels as nk

    xp, out = _inputs_and_outputs(images, constant, None)
    threads = _threads()
    for rows, w in groups:
        if threads > 1:
            nk.transport_parallel(xp, rows, index, pixels, w, appearance, rho, out, 4 * threads)
        else:
            nk.transport_serial(xp, rows, index, pixels, w, appearance, rho, out)
    return out


def denoise_images(
    images: np.ndarray, pack: dict[str, Any], blank_threshold: float, gate: dict[str, Any] | None
) -> np.ndarray:
    """Algorithm 1 (with s² and the optional novelty gate) on images ``(B, 40, 40)`` float32.

    Args:
        images: C-contiguous float32 images.
        pack: the denoiser's packed matrices as NumPy arrays, ``mats_t`` transposed to (tiles,
            columns, 64) (``PatchDenoiser._fused_arrays``).
        blank_threshold: a patch with every pixel below it is blank.
        gate: ``None``, or ``threshold`` (per tile) with the s² = 0 pack's ``inv_s2``,
            ``const`` and ``wq`` (w(0) / scale(s²)²).
    """
    from anticipation.models import _numba_kernels as nk

    out = np.empty_like(images)
    none = np.zeros((0,), np.float32)
    g = gate or {}
    packed = (
        *(pack[n] for n in ("mats_t", "off", "inv_s2", "const", "wq", "scale")),
        np.float32(pack["w_sign"]),
        *(pack[n] for n in ("cen_c", "cen_u", "has_mix", "bg")),
        np.float32(blank_threshold),
        g.get("threshold", none),
        g.get("inv_s2", pack["inv_s2"]),
        g.get("const", pack["const"]),
        g.get("wq", pack["wq"]),
    )
    run = nk.denoise_parallel if _threads() > 1 else nk.denoise_serial
    run(images, packed, out)
    return out
