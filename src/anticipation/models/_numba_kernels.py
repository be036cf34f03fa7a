"""The Numba builds behind :mod:`anticipation.models.cpu_kernels` (imported only when used).

Each kernel is one function for a span of items of its outer loop (pixels of Eq. 1) or for
one item (a tile of the denoiser) and two drivers over them: ``*_serial`` (a plain loop, no
threading layer) and ``*_parallel`` (``prange``). An item's sums do not depend on the span it
falls in or on the thread that runs it, so a build gives the same numbers at any thread count;
the serial and the parallel build are compiled apart and may round the vectorised sums in
another order (the last bits). Distinct driver names give distinct on-disk caches.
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
def _span(s, n_spans, n):
    """Items ``[p0, p1)`` of span ``s`` of ``n_spans`` equal spans of ``n`` (empty past ``n``)."""
    size = (n + n_spans - 1) // n_spans
    p0 = min(s * size, n)
    return p0, min(p0 + size, n)


@numba.njit(**_JIT)
def _hidden_sum(p, j, x, w_in, b_in):
    """The sigmoid of hidden unit ``j`` of pixel ``p`` for gathered inputs ``x``."""
    acc = np.float32(0.0)
    for i in range(w_in.shape[2]):
        acc += w_in[p, j, i] * x[i]
    return np.float32(1.0) / (np.float32(1.0) + np.exp(-(acc + b_in[p, j])))


@numba.njit(**_JIT)
def _three_rows(p, b, xg, w_in, b_in, w_out, b_out, out, pixel):
    """Eq. 1 at pixel ``p`` for gathered rows ``b .. b + 2``: each weight loaded once for three."""
    o0, o1, o2 = b_out[p], b_out[p], b_out[p]
    for j in range(w_in.shape[1]):
        a0, a1, a2 = np.float32(0.0), np.float32(0.0), np.float32(0.0)
        for i in range(w_in.shape[2]):
            w = w_in[p, j, i]
            a0 += w * xg[b, i]
            a1 += w * xg[b + 1, i]
            a2 += w * xg[b + 2, i]
        o0 += w_out[p, j] / (np.float32(1.0) + np.exp(-(a0 + b_in[p, j])))
        o1 += w_out[p, j] / (np.float32(1.0) + np.exp(-(a1 + b_in[p, j])))
        o2 += w_out[p, j] / (np.float32(1.0) + np.exp(-(a2 + b_in[p, j])))
    out[b, pixel] = o0
    out[b + 1, pixel] = o1
    out[b + 2, pixel] = o2


@numba.njit(**_JIT)
def _two_rows(p, b, xg, w_in, b_in, w_out, b_out, out, pixel):
    """Eq. 1 at pixel ``p`` for gathered rows ``b`` and ``b + 1``."""
    o0, o1 = b_out[p], b_out[p]
    for j in range(w_in.shape[1]):
        a0, a1 = np.float32(0.0), np.float32(0.0)
        for i in range(w_in.shape[2]):
            w = w_in[p, j, i]
            a0 += w * xg[b, i]
            a1 += w * xg[b + 1, i]
        o0 += w_out[p, j] / (np.float32(1.0) + np.exp(-(a0 + b_in[p, j])))
        o1 += w_out[p, j] / (np.float32(1.0) + np.exp(-(a1 + b_in[p, j])))
    out[b, pixel] = o0
    out[b + 1, pixel] = o1


@numba.njit(**_JIT)
def _pixel_span(p0, p1, cols, index, pixels, w_in, b_in, w_out, b_out, out):
    """Eq. 1 at active pixels ``p0 .. p1 - 1`` for every input row, into ``out[b, pixels[p]]``.

    Per pixel: gather its inputs of every row (one buffer for the span), then the hidden units
    three rows at a time (each weight loaded once for the three: on a 3-image batch, the act
    loop's candidate plans, 17 % faster than a pair and a single), a pair or a single row for
    the rest, the output layer last. The blocks vectorise their sums apart, so a row's result
    can differ in the last bits with its place in the batch (measured: up to 2e-7).
    """
    nb, n_in = cols.shape[0], w_in.shape[2]
    xg = np.empty((nb, n_in), np.float32)
    for p in range(p0, p1):
        for b in range(nb):
            for i in range(n_in):
                xg[b, i] = cols[b, index[p, i]]
        b = 0
        while b + 3 <= nb:
            _three_rows(p, b, xg, w_in, b_in, w_out, b_out, out, pixels[p])
            b += 3
        if b + 2 <= nb:
            _two_rows(p, b, xg, w_in, b_in, w_out, b_out, out, pixels[p])
            b += 2
        if b < nb:
            o0 = b_out[p]
            for j in range(w_in.shape[1]):
                o0 += w_out[p, j] * _hidden_sum(p, j, xg[b], w_in, b_in)
            out[b, pixels[p]] = o0


@numba.njit(**_JIT)
def pixel_mlp_serial(cols, index, pixels, w_in, b_in, w_out, b_out, out):
    """Every pixel, one after the other."""
    _pixel_span(0, w_in.shape[0], cols, index, pixels, w_in, b_in, w_out, b_out, out)


@numba.njit(parallel=True, **_JIT)
def pixel_mlp_parallel(cols, index, pixels, w_in, b_in, w_out, b_out, out, n_spans):
    """Every pixel, in ``n_spans`` spans of pixels spread over the threads."""
    for s in numba.prange(n_spans):
        p0, p1 = _span(s, n_spans, w_in.shape[0])
        _pixel_span(p0, p1, cols, index, pixels, w_in, b_in, w_out, b_out, out)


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
def _project(k, xs, mats_t, z):
    """z[b, i] = xs[b] · mats_t[k, i] for every image b and column i, two images at a time."""
    nb, width, d = xs.shape[0], mats_t.shape[1], mats_t.shape[2]
    for i in range(width):
        b = 0
        while b + 2 <= nb:
            a0, a1 = np.float32(0.0), np.float32(0.0)
            for e in range(d):
                m = mats_t[k, i, e]
                a0 += m * xs[b, e]
                a1 += m * xs[b + 1, e]
            z[b, i] = a0
            z[b + 1, i] = a1
            b += 2
        if b < nb:
            a0 = np.float32(0.0)
            for e in range(d):
                a0 += mats_t[k, i, e] * xs[b, e]
            z[b, i] = a0


@numba.njit(**_JIT)
def _tile(k, images, pack, out):
    """Algorithm 1 at tile ``k`` of every image (``cpu_kernels.denoise_images``).

    ``pack`` is the tuple ``(mats_t, off, inv_s2, const, wq, scale, w_sign, cen_c, cen_u,
    has_mix, bg, blank_threshold, gate, gate_inv_s2, gate_const, gate_wq)``.

    ``mats_t`` is the packed matrix transposed, (tiles, m(q + 1), d): each projection is one
    dot product over the patch, two images at a time (each matrix row loaded once for both).
    """
    mats_t, off, inv_s2, const, wq, scale, w_sign, cen_c, cen_u, has_mix, bg = pack[:11]
    blank_threshold, gate, gate_inv_s2, gate_const, gate_wq = pack[11:]
    n_tiles, width, d = mats_t.shape
    m_max, q = off.shape[1], off.shape[2]
    nb, size = images.shape[0], images.shape[1]
    n_grid = int(np.sqrt(n_tiles) + 0.5)
    tile = size // n_grid
    patch = int(np.sqrt(d) + 0.5)
    border = (patch - tile) // 2
    use_gate = gate.shape[0] == n_tiles
    r0 = (k // n_grid) * tile - border
    c0 = (k % n_grid) * tile - border
    xs = np.empty((nb, d), np.float32)
    z = np.empty((nb, width), np.float32)
    sq = np.empty(nb, np.float32)
    top = np.empty(nb, np.float32)
    yj = np.empty(max(q, 1), np.float32)
    two = np.float32(2.0)
    for b in range(nb):
        sq[b], top[b] = _patch(images, b, r0, c0, patch, xs[b])
    _project(k, xs, mats_t, z)
    for b in range(nb):
        x, xx, mx = xs[b], sq[b], top[b]
        best, j, best0 = np.float32(np.inf), 0, np.float32(np.inf)
        for u in range(m_max):
            xc = z[b, m_max * q + u]
            quad, quad0 = np.float32(0.0), np.float32(0.0)
            for t in range(q):
                y = z[b, u * q + t] - off[k, u, t]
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
            yj[t] = (z[b, j * q + t] - off[k, j, t]) / scale[k, j, t]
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
def denoise_serial(images, pack, out):
    """Every tile, one after the other."""
    for k in range(pack[0].shape[0]):
        _tile(k, images, pack, out)


@numba.njit(parallel=True, **_JIT)
def denoise_parallel(images, pack, out):
    """Every tile, spread over the threads."""
    for k in numba.prange(pack[0].shape[0]):
        _tile(k, images, pack, out)


@numba.njit(**_JIT)
def _transport_span(p0, p1, xp, rows, index, pixels, w, appearance, rho, out):
    """The transport model at pixels ``p0 .. p1 - 1`` of images ``rows`` under one command.

    ``xp`` holds the images with a trailing 0 (the source outside the image), ``w`` the
    command's source weights (P, S): the window first, then the appearance source when
    ``S`` exceeds the window; ``rho`` the reaction. Output ``out[rows[b], pixels[p]]``.
    """
    n_win = index.shape[1]
    has_app = w.shape[1] > n_win
    for p in range(p0, p1):
        for b in range(rows.shape[0]):
            r = rows[b]
            y = np.float32(0.0)
            for s in range(n_win):
                y += w[p, s] * xp[r, index[p, s]]
            if has_app:
                y += w[p, n_win] * appearance[p]
            out[r, pixels[p]] = y + rho[p] * y * (np.float32(1.0) - y) * (np.float32(2.0) * y - 1)


@numba.njit(**_JIT)
def transport_serial(xp, rows, index, pixels, w, appearance, rho, out):
    """Every pixel, one after the other."""
    _transport_span(0, index.shape[0], xp, rows, index, pixels, w, appearance, rho, out)


@numba.njit(parallel=True, **_JIT)
def transport_parallel(xp, rows, index, pixels, w, appearance, rho, out, n_spans):
    """Every pixel, in ``n_spans`` spans spread over the threads."""
    for s in numba.prange(n_spans):
        p0, p1 = _span(s, n_spans, index.shape[0])
        _transport_span(p0, p1, xp, rows, index, pixels, w, appearance, rho, out)
