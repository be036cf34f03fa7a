"""The Numba builds behind :mod:`anticipation.models.cpu_kernels` (imported only when used).

Each kernel is one function per item of its outer loop (a pixel of Eq. 1, a tile of the
denoiser) and two drivers over the items: ``*_serial`` (a plain loop, no threading layer) and
``*_parallel`` (``prange``). The item function does all of the item's sums in one fixed order,
so both drivers give the same numbers. Distinct driver names give distinct on-disk caches.
"""

from __future__ import annotations

import numba
import numpy as np

_JIT = {
    "fastmath": {"reassoc", "contract", "nsz"},
    "error_model": "numpy",
    "cache": True,
    "nogil": True,
}
"""Reassociation and fused multiply-adds (the vectorised sums), but IEEE infinities and NaN as in
torch (a model with overflowing weights must give non-finite images, which the anticipator
refuses), and no Python zero-division checks (IEEE division, as torch)."""


@numba.njit(**_JIT)
def _pixel(p, cols, index, pixels, w_in, b_in, w_out, b_out, out):
    """Eq. 1 at active pixel ``p`` for every input row, into ``out[b, pixels[p]]``."""
    h_n, n_in = w_in.shape[1], w_in.shape[2]
    xg = np.empty(n_in, np.float32)
    for b in range(cols.shape[0]):
        for i in range(n_in):
            xg[i] = cols[b, index[p, i]]
        acc_out = b_out[p]
        for j in range(h_n):
            acc = np.float32(0.0)
            for i in range(n_in):
                acc += w_in[p, j, i] * xg[i]
            acc += b_in[p, j]
            acc_out += w_out[p, j] / (np.float32(1.0) + np.exp(-acc))
        out[b, pixels[p]] = acc_out


@numba.njit(**_JIT)
def pixel_mlp_serial(cols, index, pixels, w_in, b_in, w_out, b_out, out):
    """Every pixel, one after the other."""
    for p in range(w_in.shape[0]):
        _pixel(p, cols, index, pixels, w_in, b_in, w_out, b_out, out)


@numba.njit(parallel=True, **_JIT)
def pixel_mlp_parallel(cols, index, pixels, w_in, b_in, w_out, b_out, out):
    """Every pixel, spread over the threads."""
    for p in numba.prange(w_in.shape[0]):
        _pixel(p, cols, index, pixels, w_in, b_in, w_out, b_out, out)


@numba.njit(**_JIT)
def _patch(images, b, r0, c0, patch, x):
    """Cut image ``b``'s patch at (r0, c0) into ``x`` (0 outside); returns (xᵀx, max)."""
    size = images.shape[1]
    xx = np.float32(0.0)
    mx = np.float32(-np.inf)
    for r in range(patch):
        for c in range(patch):
            rr, cc = r0 + r, c0 + c
            v = np.float32(0.0)
            if 0 <= rr < size and 0 <= cc < size:
                v = images[b, rr, cc]
            x[r * patch + c] = v
            xx += v * v
            mx = max(mx, v)
    return xx, mx


@numba.njit(**_JIT)
def _tile(
    k,
    images,
    mats,
    off,
    inv_s2,
    const,
    wq,
    scale,
    w_sign,
    cen_c,
    cen_u,
    has_mix,
    bg,
    blank_threshold,
    gate,
    gate_inv_s2,
    gate_const,
    gate_wq,
    out,
):
    """Algorithm 1 at tile ``k`` of every image (``cpu_kernels.denoise_images``)."""
    n_tiles, d, width = mats.shape
    m_max, q = off.shape[1], off.shape[2]
    size = images.shape[1]
    n_grid = int(np.sqrt(n_tiles) + 0.5)
    tile = size // n_grid
    patch = int(np.sqrt(d) + 0.5)
    border = (patch - tile) // 2
    use_gate = gate.shape[0] == n_tiles
    r0 = (k // n_grid) * tile - border
    c0 = (k % n_grid) * tile - border
    x = np.empty(d, np.float32)
    z = np.empty(width, np.float32)
    yj = np.empty(max(q, 1), np.float32)
    two = np.float32(2.0)
    for b in range(images.shape[0]):
        xx, mx = _patch(images, b, r0, c0, patch, x)
        z[:] = 0.0
        for e in range(d):
            xe = x[e]
            for i in range(width):
                z[i] += xe * mats[k, e, i]
        best, j, best0 = np.float32(np.inf), 0, np.float32(np.inf)
        for u in range(m_max):
            xc = z[m_max * q + u]
            quad, quad0 = np.float32(0.0), np.float32(0.0)
            for t in range(q):
                y = z[u * q + t] - off[k, u, t]
                quad += y * y if w_sign != 0.0 else y * y * wq[k, u, t]
                if use_gate:
                    quad0 += y * y * gate_wq[k, u, t]
            dist = (xx - two * xc) * inv_s2[k, u] + const[k, u]
            dist += quad * w_sign if w_sign != 0.0 else quad
            if dist < best:
                best, j = dist, u
            if use_gate:
                best0 = min(best0, (xx - two * xc) * gate_inv_s2[k, u] + gate_const[k, u] + quad0)
        for t in range(q):
            yj[t] = (z[j * q + t] - off[k, j, t]) / scale[k, j, t]
        blank = mx < blank_threshold or not has_mix[k]
        novel = use_gate and not blank and best0 > gate[k]
        for r in range(tile):
            for c in range(tile):
                e = r * tile + c
                if blank:
                    v = bg[k, e]
                elif novel:
                    v = x[(r + border) * patch + c + border]
                else:
                    v = cen_c[k, j, e]
                    for t in range(q):
                        v += cen_u[k, j, e, t] * yj[t]
                out[b, r0 + border + r, c0 + border + c] = v


@numba.njit(**_JIT)
def denoise_serial(
    images,
    mats,
    off,
    inv_s2,
    const,
    wq,
    scale,
    w_sign,
    cen_c,
    cen_u,
    has_mix,
    bg,
    blank_threshold,
    gate,
    gate_inv_s2,
    gate_const,
    gate_wq,
    out,
):
    """Every tile, one after the other."""
    for k in range(mats.shape[0]):
        _tile(
            k,
            images,
            mats,
            off,
            inv_s2,
            const,
            wq,
            scale,
            w_sign,
            cen_c,
            cen_u,
            has_mix,
            bg,
            blank_threshold,
            gate,
            gate_inv_s2,
            gate_const,
            gate_wq,
            out,
        )


@numba.njit(parallel=True, **_JIT)
def denoise_parallel(
    images,
    mats,
    off,
    inv_s2,
    const,
    wq,
    scale,
    w_sign,
    cen_c,
    cen_u,
    has_mix,
    bg,
    blank_threshold,
    gate,
    gate_inv_s2,
    gate_const,
    gate_wq,
    out,
):
    """Every tile, spread over the threads."""
    for k in numba.prange(mats.shape[0]):
        _tile(
            k,
            images,
            mats,
            off,
            inv_s2,
            const,
            wq,
            scale,
            w_sign,
            cen_c,
            cen_u,
            has_mix,
            bg,
            blank_threshold,
            gate,
            gate_inv_s2,
            gate_const,
            gate_wq,
            out,
        )
