"""Many mixtures of PPCA fitted at once: P1's 100 tile mixtures in a few batched EM runs.

:meth:`MixturePPCA.fit <anticipation.denoise.mppca.MixturePPCA.fit>` runs one mixture's EM.
The patch denoiser fits 100 small ones (quick scale: up to 16 units of 64-d patches and 1 500
patches per tile), and there the mixtures' own arithmetic is a small part of the time: profiled
on the quick scale's q = 5 denoiser (AVX2 EPYC, one thread), 27.3 s per denoiser, of which the
64 × 64 eigendecompositions 10.6 s and the rest kernel launches and Python for 100 × 30 steps of
a dozen small kernels each. :func:`fit_many` stacks the mixtures of a batch of tiles (padded to
the batch's largest N and m; padding rows and units are masked out of every sum) so that an EM
step is one set of batched kernels and one batched ``eigh`` per batch.

It is the same EM as :meth:`MixturePPCA.fit`, step by step: every point assigned to its nearest
initial centre and one M-step, then ``n_iter`` × (E-step, M-step, remove-and-split), where the
remove-and-split is MixturePPCA's own :func:`~anticipation.denoise.mppca.split_weak_units`, run
per mixture on the host (the units' parameters visit the host once per step and batch, not
once per step and tile). A test compares it with fitting each mixture alone: the same to
rounding. Batches are chosen so that the largest intermediate (the projections, G × N × m × q
float64) stays under ``max_elements``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from anticipation.denoise.mppca import (
    LOG_2PI,
    MixturePPCA,
    _as_data,
    ppca_from_covariances,
    split_weak_units,
)
from anticipation.device import resolve_device
from anticipation.errors import ConfigError

MAX_ELEMENTS = 1 << 24
"""Largest G × N × m × max(q, 1) of one batch (128 MiB of float64 projections)."""

MAX_PADDING = 1.25
"""Largest ratio of a batch's padded G × N × m to the sum of its mixtures' own N × m."""

_SHARED = ("n_components", "n_iter", "split", "reg", "resp_tol")


def fit_many(
    mixtures: Sequence[MixturePPCA],
    data: Sequence[Any],
    means_init: Sequence[Any],
    *,
    device: Any = None,
    max_elements: int = MAX_ELEMENTS,
    on_batch: Any = None,
    batched: bool = True,
) -> list[MixturePPCA]:
    """Fit ``mixtures[k]`` to ``data[k]`` (N_k, d) from ``means_init[k]`` (m_k, d), every k.

    The result is that of ``mixtures[k].fit(data[k], means_init=means_init[k], device=device)``
    for each k (to rounding). Mixtures that differ in q, ``n_iter``, ``split``, ``reg`` or
    ``resp_tol``, or that stop early (``tol`` > 0), are fitted one by one that way.

    Args:
        mixtures: unfitted :class:`MixturePPCA` estimators (their ``n_units`` may differ).
        data: each mixture's training data; all of one dimension d.
        means_init: each mixture's initial centres (a Neural Gas run).
        device: where the EM runs (as in :meth:`MixturePPCA.fit`).
        max_elements: bound on one batch's largest intermediate (speed and memory only).
        on_batch: optional callable(number of mixtures just fitted), e.g. a progress bar.
        batched: ``False`` fits each mixture alone, one after the other (what the CPU runs
            faster on large tiles: ``patches._batched_em``).

    Returns:
        ``list(mixtures)``, fitted.
    """
    if not len(mixtures) == len(data) == len(means_init):
        raise ConfigError(
            f"fit_many: {len(mixtures)} mixtures, {len(data)} data sets and "
            f"{len(means_init)} initialisations; allowed: one of each per mixture"
        )
    dev = resolve_device(device, where="fit_many")
    unlike = len({tuple(getattr(m, a) for a in _SHARED) for m in mixtures}) > 1
    if not batched or unlike or any(m.tol > 0 for m in mixtures):
        for mix, x, c in zip(mixtures, data, means_init, strict=True):
            mix.fit(x, means_init=c, device=dev)
            if on_batch is not None:
                on_batch(1)
        return list(mixtures)
    xs, inits = [], []
    for k, (mix, x, c) in enumerate(zip(mixtures, data, means_init, strict=True)):
        mix._validate_params()
        t = _as_data(x, f"fit_many: data[{k}]")
        mix._check_fit_data(t, f"fit_many: mixture {k}")
        init = np.asarray(c, dtype=np.float64)
        if init.shape != (mix.n_units, t.shape[1]) or (xs and t.shape[1] != xs[0].shape[1]):
            raise ConfigError(
                f"fit_many: means_init[{k}] has shape {init.shape} for data of shape "
                f"{tuple(t.shape)}; allowed: ({mix.n_units}, d), one d for every mixture"
            )
        xs.append(t)
        inits.append(init)
    q = mixtures[0].n_components if mixtures else 0
    for batch in _batches([x.shape[0] for x in xs], [m.n_units for m in mixtures], q, max_elements):
        _BatchEM(
            [mixtures[k] for k in batch], [xs[k] for k in batch], [inits[k] for k in batch], dev
        ).fit()
        if on_batch is not None:
            on_batch(len(batch))
    return list(mixtures)


def _batches(n: list[int], m: list[int], q: int, max_elements: int) -> list[list[int]]:
    """Mixture indices in groups (largest N·m first) that are fitted as one batch.

    A group's padded G × N × m × max(q, 1) stays within ``max_elements`` and its padded
    G × N × m within :data:`MAX_PADDING` times the sum of its mixtures' own N × m.
    """
    width = max(q, 1)
    groups: list[list[int]] = []
    n_max = m_max = work = 0
    for k in sorted(range(len(n)), key=lambda i: (-n[i] * m[i], i)):
        nn, mm, ww = max(n_max, n[k]), max(m_max, m[k]), work + n[k] * m[k]
        padded = (len(groups[-1]) + 1) * nn * mm if groups else 0
        if groups and padded * width <= max_elements and padded <= MAX_PADDING * ww:
            groups[-1].append(k)
            n_max, m_max, work = nn, mm, ww
        else:
            groups.append([k])
            n_max, m_max, work = n[k], m[k], n[k] * m[k]
    return groups


class _BatchEM:
    """The EM of G mixtures stacked along a leading axis (padding masked)."""

    def __init__(
        self, mixes: list[MixturePPCA], xs: list[torch.Tensor], inits: list[np.ndarray], dev
    ) -> None:
        self.mixes, self.dev = mixes, dev
        g, d, q = len(mixes), xs[0].shape[1], mixes[0].n_components
        self.n = [x.shape[0] for x in xs]
        self.m = [mix.n_units for mix in mixes]
        n_max, m_max = max(self.n), max(self.m)
        f64 = {"dtype": torch.float64, "device": dev}
        self.x = torch.zeros(g, n_max, d, **f64)
        self.rows = torch.zeros(g, n_max, dtype=torch.bool, device=dev)
        self.units = torch.zeros(g, m_max, dtype=torch.bool, device=dev)
        means = np.zeros((g, m_max, d))
        for i, (x, init) in enumerate(zip(xs, inits, strict=True)):
            self.x[i, : x.shape[0]] = x.to(dev)
            self.rows[i, : x.shape[0]] = True
            self.units[i, : self.m[i]] = True
            means[i, : self.m[i]] = init
        self.n_t = torch.tensor(self.n, **f64)
        self.p = {  # the units' parameters, (G, m_max, ...) NumPy arrays between steps
            "means": means,
            "weights": np.zeros((g, m_max)),
            "components": np.zeros((g, m_max, d, q)),
            "lams": np.ones((g, m_max, q)),
            "s2": np.ones((g, m_max)),
        }
        self.q, self.d = q, d
        tmpl = mixes[0]
        self.n_iter, self.split, self.reg, self.resp_tol = (
            tmpl.n_iter,
            tmpl.split,
            tmpl.reg,
            tmpl.resp_tol,
        )

    def _dev(self, name: str) -> torch.Tensor:
        return torch.as_tensor(self.p[name], device=self.dev)

    def fit(self) -> None:
        """Initialise, run ``n_iter`` steps and write each mixture's fitted attributes."""
        d2 = torch.cdist(self.x, self._dev("means")) ** 2
        d2.masked_fill_(~self.units[:, None, :], math.inf)
        hard = torch.full_like(d2, -math.inf)
        hard.scatter_(2, d2.argmin(dim=2, keepdim=True), 0.0)
        hard.masked_fill_(~self.rows[:, :, None], -math.inf)
        self._m_step(hard)
        history: list[list[float]] = [[] for _ in self.mixes]
        splits = [0] * len(self.mixes)
        for _ in range(self.n_iter):
            mean_ll, log_resp = self._e_step()
            for i, v in enumerate(mean_ll):
                history[i].append(v)
            lead_vec, lead_val = self._m_step(log_resp)
            if self.split:
                for i in range(len(self.mixes)):
                    if self.m[i] >= 2:
                        splits[i] += self._split(i, lead_vec, lead_val)
        for i, mix in enumerate(self.mixes):
            m = self.m[i]
            mix.means_ = self.p["means"][i, :m].copy()
            mix.weights_ = self.p["weights"][i, :m].copy()
            mix.components_ = self.p["components"][i, :m].copy()
            mix.explained_variance_ = self.p["lams"][i, :m].copy()
            mix.noise_variance_ = self.p["s2"][i, :m].copy()
            mix.n_features_in_ = self.d
            mix.n_splits_ = splits[i]
            mix.log_likelihood_ = history[i]
            mix.n_iter_ = len(history[i])
            mix.converged_ = False

    def _split(self, i: int, lead_vec: np.ndarray, lead_val: np.ndarray) -> int:
        m, p = self.m[i], self.p
        return split_weak_units(
            p["weights"][i, :m],
            p["means"][i, :m],
            (p["components"][i, :m], p["lams"][i, :m], p["s2"][i, :m]),
            lead_vec[i, :m],
            lead_val[i, :m],
            threshold=(self.q + 2) / self.n[i],
        )

    def _distances(self) -> torch.Tensor:
        """Line 6 of Algorithm 1 for every point and unit -> (G, N, m) (MixturePPCA's)."""
        mu, u = self._dev("means"), self._dev("components")
        lam, s2 = self._dev("lams"), self._dev("s2")
        q, d = self.q, self.d
        xi2 = torch.cdist(self.x, mu) ** 2
        y = (
            torch.einsum("gnd,gmdq->gnmq", self.x, u)
            - torch.einsum("gmd,gmdq->gmq", mu, u)[:, None]
        )
        inv_s2 = torch.zeros_like(s2) if q == d else 1.0 / s2
        resid = xi2 - (y * y).sum(-1)
        p = (y * y / lam[:, None]).sum(-1) + resid * inv_s2[:, None]
        logdet = torch.log(lam).sum(-1) + (0.0 if q == d else (d - q) * torch.log(s2))
        return p + logdet[:, None]

    def _e_step(self) -> tuple[list[float], torch.Tensor]:
        w = self._dev("weights")
        log_p = (
            -0.5 * (self._distances() + self.d * LOG_2PI) + torch.log(w.clamp_min(1e-300))[:, None]
        )
        log_p.masked_fill_(~self.units[:, None, :], -math.inf)
        ll = torch.logsumexp(log_p, dim=2)
        log_resp = (log_p - ll[:, :, None]).masked_fill_(~self.rows[:, :, None], -math.inf)
        mean_ll = (ll.masked_fill(~self.rows, 0.0).sum(1) / self.n_t).tolist()
        return mean_ll, log_resp

    def _m_step(self, log_resp: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        """MixturePPCA's M-step on every mixture; returns the leading axes (host)."""
        g, _, m_max = log_resp.shape
        d, q, dev = self.d, self.q, self.dev
        n_keys = g * m_max
        resp = log_resp.exp()
        nk = resp.sum(1)
        means = self._dev("means").reshape(n_keys, d).clone()
        comps = self._dev("components").reshape(n_keys, d, q).clone()
        lams = self._dev("lams").reshape(n_keys, q).clone()
        s2s = self._dev("s2").reshape(n_keys).clone()
        lead_vec = torch.zeros(n_keys, d, dtype=torch.float64, device=dev)
        lead_val = torch.zeros(n_keys, dtype=torch.float64, device=dev)
        # only pairs (n, i) with r_ni > resp_tol, grouped by (mixture, unit) = key
        g_idx, n_idx, u_idx = torch.nonzero(resp > self.resp_tol, as_tuple=True)
        key = g_idx * m_max + u_idx
        order = torch.argsort(key, stable=True)
        g_idx, n_idx, key = g_idx[order], n_idx[order], key[order]
        r = resp[g_idx, n_idx, u_idx[order]]
        rs = torch.zeros(n_keys, dtype=torch.float64, device=dev).index_add_(0, key, r)
        has = rs > 0
        pts = self.x[g_idx, n_idx]
        mu = torch.zeros(n_keys, d, dtype=torch.float64, device=dev).index_add_(
            0, key, r[:, None] * pts
        )
        means[has] = mu[has] / rs[has, None]
        covs = _grouped_scatter((pts - means[key]) * r.sqrt()[:, None], key, n_keys)
        covs /= rs.clamp_min(1e-300)[:, None, None]
        idx = torch.nonzero(has).flatten()
        if idx.numel():
            lams[idx], comps[idx], s2s[idx], lead_vec[idx], lead_val[idx] = ppca_from_covariances(
                covs[idx], q, self.reg
            )
        host = {
            "means": means.reshape(g, m_max, d),
            "components": comps.reshape(g, m_max, d, q),
            "lams": lams.reshape(g, m_max, q),
            "s2": s2s.reshape(g, m_max),
            "weights": nk / self.n_t[:, None],
        }
        for name, value in host.items():
            self.p[name] = value.cpu().numpy().copy()
        return (
            lead_vec.reshape(g, m_max, d).cpu().numpy(),
            lead_val.reshape(g, m_max).cpu().numpy(),
        )


def _grouped_scatter(z: torch.Tensor, key: torch.Tensor, n_keys: int) -> torch.Tensor:
    """Σ over the rows of each group of zᵀz: (P, d) rows sorted by ``key`` -> (n_keys, d, d).

    The rows of one key form a padded block of a batched matrix multiply, as in
    MixturePPCA's M-step; groups are bucketed by their row count (powers of two), so padding
    costs at most twice the rows however unequal the groups are.
    """
    d = z.shape[1]
    out = torch.zeros(n_keys, d, d, dtype=z.dtype, device=z.device)
    if not key.numel():
        return out
    counts = torch.bincount(key, minlength=n_keys)
    offsets = torch.cumsum(counts, 0) - counts
    pos = torch.arange(key.numel(), device=z.device) - offsets[key]
    level = torch.ceil(torch.log2(counts.clamp_min(1).double())).long()
    for lv in torch.unique(level[counts > 0]).tolist():
        keys = torch.nonzero((level == lv) & (counts > 0)).flatten()
        local = torch.full((n_keys,), -1, dtype=torch.long, device=z.device)
        local[keys] = torch.arange(keys.numel(), device=z.device)
        sel = local[key] >= 0
        block = torch.zeros(
            keys.numel(), int(counts[keys].max()), d, dtype=z.dtype, device=z.device
        )
        block[local[key[sel]], pos[sel]] = z[sel]
        out[keys] = torch.bmm(block.transpose(1, 2), block)
    return out
