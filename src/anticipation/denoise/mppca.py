"""Mixture of probabilistic principal component analysers (Tipping & Bishop 1999; P1 §3.4).

Each unit i of the mixture is a Gaussian with centre c_i, prior π_i and the PPCA covariance
C_i = W_i W_iᵀ + σ_i² I, W_i = U_i (Λ_i − σ_i² I)^½, where U_i (d × q) holds the q leading
eigenvectors of the unit's responsibility-weighted covariance S_i, Λ_i their eigenvalues and σ_i²
the mean of the d − q discarded eigenvalues (the closed-form M-step of Tipping & Bishop 1999,
§3.2/App. C). With ξ = x − c_i and y = U_iᵀ ξ::

    −2 ln p(x | i) = Σ_j y_j² / λ_ij + (ξᵀξ − yᵀy) / σ_i² + ln det Λ_i + (d − q) ln σ_i² + d ln 2π

which is also P1's normalised Mahalanobis distance (Algorithm 1, line 6) up to the constant.

Fitting (Hoffmann 2005, as P1 §3.4 describes): centres from Neural Gas, then ``n_iter`` = 30 EM
steps with responsibilities in the log domain; after each step every unit whose prior fell below
(q + 2)/N is removed and the unit with the largest prior is split in two (so m stays constant).
A split places the halves at c ± √(2/π)·√λ₁·u₁ (the means of the two halves of a Gaussian cut
through its centre along its leading axis u₁), each with half the prior and the parent's
subspace.

The generic EM loop lives in :class:`BaseEM` (initialise, E-step, M-step, a hook after each step);
:class:`MixturePPCA` fills in the hooks.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar

import numpy as np
import torch

from anticipation._estimator import Estimator, InstanceOf, Interval, Options
from anticipation._seeding import resolve_rng
from anticipation.denoise.neural_gas import neural_gas_many
from anticipation.device import resolve_device
from anticipation.errors import ConfigError, ConvergenceWarning

LOG_2PI = math.log(2.0 * math.pi)
SPLIT_OFFSET = math.sqrt(2.0 / math.pi)


class BaseEM(Estimator):
    """Expectation maximisation with small hooks, in the manner of scikit-learn's BaseMixture.

    Subclasses implement :meth:`_initialize` (set the parameters from the data),
    :meth:`_e_step` (return the per-sample log-likelihood and log-responsibilities),
    :meth:`_m_step` (update the parameters from them) and may override :meth:`_after_m_step`
    (e.g. to remove and split units). :meth:`fit` runs ``n_iter`` steps, or stops early when the
    mean log-likelihood improves by less than ``tol``.
    """

    n_iter: int
    tol: float

    def _initialize(self, x: torch.Tensor, rng: np.random.Generator, init: Any) -> None:
        raise NotImplementedError

    def _e_step(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError

    def _m_step(self, x: torch.Tensor, log_resp: torch.Tensor) -> None:
        raise NotImplementedError

    def _after_m_step(self, x: torch.Tensor) -> None:
        """Hook called after every M-step (default: nothing)."""

    def _fit_em(self, x: torch.Tensor, rng: np.random.Generator, init: Any = None) -> None:
        self._initialize(x, rng, init)
        self.log_likelihood_ = []
        prev = -math.inf
        self.converged_ = False
        for _ in range(self.n_iter):
            ll, log_resp = self._e_step(x)
            mean_ll = float(ll.mean())
            self.log_likelihood_.append(mean_ll)
            self._m_step(x, log_resp)
            self._after_m_step(x)
            if self.tol > 0 and abs(mean_ll - prev) < self.tol:
                self.converged_ = True
                break
            prev = mean_ll
        self.n_iter_ = len(self.log_likelihood_)
        if self.tol > 0 and not self.converged_:
            warnings.warn(
                f"{type(self).__name__}: EM did not converge to tol={self.tol} within "
                f"n_iter={self.n_iter} steps; increase n_iter or tol",
                ConvergenceWarning,
                stacklevel=3,
            )


def _as_data(x: Any, name: str, device: torch.device | None = None) -> torch.Tensor:
    t = torch.as_tensor(np.asarray(x, dtype=np.float64), device=device)
    if t.ndim != 2 or t.shape[0] < 1 or t.shape[1] < 1:
        raise ConfigError(f"{name}: x must be a non-empty (N, d) array; got {tuple(t.shape)}")
    return t


class MixturePPCA(BaseEM):
    """A mixture of m probabilistic PCA units with q components each (Tipping & Bishop 1999).

    Args:
        n_units: m (P1 uses N/100 + 1 per tile, chosen by the patch denoiser).
        n_components: q in [0, d]; 0 makes every unit an isotropic Gaussian.
        n_iter: EM steps (P1: 30).
        tol: stop early when the mean log-likelihood changes by less than this (0: never; P1
            runs all ``n_iter`` steps).
        init: ``"neural_gas"`` (P1) or ``"random"`` (centres at random data points).
        split: remove units whose prior falls below (q + 2)/N and split the largest (P1).
        reg: floor on σ² and on the eigenvalues (keeps degenerate units finite).
        resp_tol: responsibilities below this do not enter a unit's covariance (speed; their
            total weight is negligible next to the unit's).
        t_max_per_unit: Neural Gas steps per unit (thesis: 3 000).
        seed: int, NumPy generator or ``None``.
        progress: progress bars (``None``: only on a terminal).

    Attributes:
        means_: (m, d) centres c_i.
        weights_: (m,) priors π_i.
        components_: (m, d, q) orthonormal eigenvectors U_i (columns).
        explained_variance_: (m, q) eigenvalues Λ_i, descending.
        noise_variance_: (m,) σ_i².
        log_likelihood_: mean log-likelihood before each M-step.
        n_splits_: number of remove-and-split operations done.
    """

    _parameter_constraints: ClassVar[dict[str, list]] = {
        "n_units": [Interval(int, 1, None)],
        "n_components": [Interval(int, 0, None)],
        "n_iter": [Interval(int, 0, None)],
        "tol": [Interval(float, 0, None)],
        "init": [Options(("neural_gas", "random"))],
        "split": [InstanceOf((bool,))],
        "reg": [Interval(float, 0, None, closed="neither")],
        "resp_tol": [Interval(float, 0, 1, closed="left")],
        "t_max_per_unit": [Interval(float, 0, None, closed="neither")],
        "seed": [Interval(int, 0, None), InstanceOf((np.random.Generator,), allow_none=True)],
        "progress": [InstanceOf((bool,), allow_none=True)],
    }

    def __init__(
        self,
        *,
        n_units: int = 1,
        n_components: int = 5,
        n_iter: int = 30,
        tol: float = 0.0,
        init: str = "neural_gas",
        split: bool = True,
        reg: float = 1e-6,
        resp_tol: float = 1e-8,
        t_max_per_unit: float = 3000.0,
        seed: int | np.random.Generator | None = 0,
        progress: bool | None = None,
    ) -> None:
        self.n_units = n_units
        self.n_components = n_components
        self.n_iter = n_iter
        self.tol = tol
        self.init = init
        self.split = split
        self.reg = reg
        self.resp_tol = resp_tol
        self.t_max_per_unit = t_max_per_unit
        self.seed = seed
        self.progress = progress

    # ------------------------------------------------------------------ public
    def fit(
        self, x: Any, *, means_init: np.ndarray | None = None, device: Any = None
    ) -> MixturePPCA:
        """Fit the mixture to the rows of ``x`` (N, d).

        Args:
            x: training data (N, d).
            means_init: optional (n_units, d) initial centres (e.g. a cached Neural Gas run);
                replaces the ``init`` step.
            device: where the E- and M-steps run (``"cpu"``, ``"cuda"``, ``"auto"``, a
                ``torch.device``; ``None``: :func:`~anticipation.device.default_device`). The
                data stay there for the whole fit; the m units' parameters (a few KB) visit
                the host once per step for the sequential unit splitting. The fitted
                parameters are NumPy arrays whatever the device.

        Returns:
            ``self``.
        """
        self._validate_params()
        dev = resolve_device(device, where="MixturePPCA.fit")
        t = _as_data(x, "MixturePPCA.fit", dev)
        self._check_fit_data(t, "MixturePPCA.fit")
        self.n_features_in_ = t.shape[1]
        self.n_splits_ = 0
        self._fit_em(t, resolve_rng(self.seed), means_init)
        return self

    def _check_fit_data(self, t: torch.Tensor, where: str) -> None:
        """A :class:`ConfigError` unless q ≤ d and m ≤ N for the training data ``t`` (N, d)."""
        d = t.shape[1]
        if self.n_components > d:
            raise ConfigError(
                f"The 'n_components' parameter of MixturePPCA must be an int in [0, {d}] (the "
                f"data dimension). Got {self.n_components} instead."
            )
        if self.n_units > t.shape[0]:
            raise ConfigError(
                f"{where}: n_units={self.n_units} exceeds the {t.shape[0]} data points; "
                "decrease n_units"
            )

    def score_samples(self, x: Any) -> np.ndarray:
        """Log-likelihood ln p(x) of each row of ``x`` (N, d) under the mixture -> (N,)."""
        self._check_is_fitted()
        ll, _ = self._e_step(_as_data(x, "MixturePPCA.score_samples"))
        return ll.numpy()

    def score(self, x: Any, y: Any = None) -> float:
        """Mean log-likelihood of the rows of ``x`` (N, d) under the mixture (higher is better).

        scikit-learn's ``score`` of a density model (as ``GaussianMixture.score``), so
        model-selection tools (``GridSearchCV``) compare mixtures by held-out likelihood.

        Args:
            x: data (N, d).
            y: ignored (scikit-learn's signature).
        """
        return float(np.mean(self.score_samples(x)))

    def predict_proba(self, x: Any) -> np.ndarray:
        """Responsibilities p(i | x) -> (N, m)."""
        self._check_is_fitted()
        _, log_resp = self._e_step(_as_data(x, "MixturePPCA.predict_proba"))
        return log_resp.exp().numpy()

    def unit_covariances(self) -> np.ndarray:
        """The units' model covariances C_i = U_i Λ_i U_iᵀ + σ_i² (I − U_i U_iᵀ) -> (m, d, d)."""
        self._check_is_fitted()
        u = self.components_
        eye = np.eye(self.n_features_in_)
        s2 = self.noise_variance_[:, None, None]
        return np.einsum("mdq,mq,meq->mde", u, self.explained_variance_, u) + s2 * (
            eye - np.einsum("mdq,meq->mde", u, u)
        )

    def mahalanobis(self, x: Any, noise: float = 0.0) -> np.ndarray:
        """P1 Algorithm 1 line 6: p_i for every row of ``x`` and unit i -> (N, m).

        p_i = yᵀΛ⁻¹y + (ξᵀξ − yᵀy)/σ² + ln det Λ + (d − q) ln σ², ξ = x − c_i, y = U_iᵀξ.
        With ``noise`` = s² > 0, Λ → Λ + s² and σ² → σ² + s²: −2 ln N(x; c_i, C_i + s² I) up to
        d ln 2π, the score of a sample of unit i observed with white noise of variance s².
        """
        self._check_is_fitted()
        if not (math.isfinite(noise) and noise >= 0):
            raise ConfigError(f"MixturePPCA.mahalanobis: noise = {noise!r}; allowed: >= 0")
        t = _as_data(x, "MixturePPCA.mahalanobis")
        return self._distances(t, noise).numpy()

    # ------------------------------------------------------------------ EM hooks
    def _initialize(self, x: torch.Tensor, rng: np.random.Generator, init: Any) -> None:
        n, d = x.shape
        m, q = self.n_units, self.n_components
        if init is not None:
            means = np.asarray(init, dtype=np.float64)
            if means.shape != (m, d):
                raise ConfigError(
                    f"MixturePPCA.fit: means_init must have shape ({m}, {d}); got {means.shape}"
                )
        elif self.init == "random" or m == 1:
            host = x.cpu().numpy()
            means = host[rng.choice(n, size=m, replace=False)]
            if m == 1:
                means = host.mean(axis=0, keepdims=True)
        else:
            (means,) = neural_gas_many(  # NumPy, on the host, once per fit
                [x.cpu().numpy()],
                [m],
                rng,
                t_max_per_unit=self.t_max_per_unit,
                progress=self.progress,
            )
        # Initial responsibilities: hard assignment to the nearest centre, then one M-step.
        dev = x.device
        mu = torch.as_tensor(means, dtype=torch.float64, device=dev)
        d2 = torch.cdist(x, mu) ** 2
        hard = torch.full((n, m), -math.inf, dtype=torch.float64, device=dev)
        hard.scatter_(1, d2.argmin(dim=1, keepdim=True), 0.0)
        self.means_ = mu.clone()
        self.weights_ = torch.full((m,), 1.0 / m, dtype=torch.float64, device=dev)
        self.components_ = torch.zeros(m, d, q, dtype=torch.float64, device=dev)
        self.explained_variance_ = torch.ones(m, q, dtype=torch.float64, device=dev)
        self.noise_variance_ = torch.ones(m, dtype=torch.float64, device=dev)
        self._m_step(x, hard)
        # Units that got no point keep their centre and a unit-scale isotropic covariance.
        self._to_numpy()

    def _distances(self, x: torch.Tensor, noise: float = 0.0) -> torch.Tensor:
        """Algorithm 1 line 6 for all units (with white noise s² added, see mahalanobis)."""
        dev = x.device
        mu = torch.as_tensor(self.means_, device=dev)
        u = torch.as_tensor(self.components_, device=dev)
        lam = torch.as_tensor(self.explained_variance_, device=dev) + noise
        s2 = torch.as_tensor(self.noise_variance_, device=dev) + noise
        d, q = x.shape[1], u.shape[2]
        xi2 = torch.cdist(x, mu) ** 2  # (N, m)
        y = torch.einsum("nd,mdq->nmq", x, u) - torch.einsum("md,mdq->mq", mu, u)[None]
        inv_s2 = torch.zeros_like(s2) if q == d else 1.0 / s2
        resid = xi2 - (y * y).sum(-1)
        p = (y * y / lam[None]).sum(-1) + resid * inv_s2[None]
        logdet = torch.log(lam).sum(-1) + (0.0 if q == d else (d - q) * torch.log(s2))
        return p + logdet[None]

    def _e_step(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        d = x.shape[1]
        w = torch.as_tensor(self.weights_, device=x.device)
        log_p = -0.5 * (self._distances(x) + d * LOG_2PI) + torch.log(w.clamp_min(1e-300))[None]
        ll = torch.logsumexp(log_p, dim=1)
        return ll, log_p - ll[:, None]

    def _m_step(self, x: torch.Tensor, log_resp: torch.Tensor) -> None:
        n, d = x.shape
        m, q = self.n_units, self.n_components
        resp = log_resp.exp()
        nk = resp.sum(0)
        dev = x.device
        means = torch.as_tensor(self.means_, device=dev).clone()
        comps = torch.as_tensor(self.components_, device=dev).clone()
        lams = torch.as_tensor(self.explained_variance_, device=dev).clone()
        s2s = torch.as_tensor(self.noise_variance_, device=dev).clone()
        lead_vec = torch.zeros(m, d, dtype=torch.float64, device=dev)
        lead_val = torch.zeros(m, dtype=torch.float64, device=dev)
        # Sparse, vectorised weighted covariances: only pairs (n, i) with r_ni > resp_tol,
        # grouped by unit into a padded (m, L, d) block, so one batched matmul gives every S_i.
        n_idx, u_idx = torch.nonzero(resp > self.resp_tol, as_tuple=True)
        order = torch.argsort(u_idx, stable=True)
        n_idx, u_idx = n_idx[order], u_idx[order]
        r = resp[n_idx, u_idx]
        counts = torch.bincount(u_idx, minlength=m)
        rs = torch.zeros(m, dtype=torch.float64, device=dev).index_add_(0, u_idx, r)
        has = rs > 0
        mu = torch.zeros(m, d, dtype=torch.float64, device=dev)
        mu = mu.index_add_(0, u_idx, r[:, None] * x[n_idx])
        means[has] = mu[has] / rs[has, None]
        offsets = torch.cumsum(counts, 0) - counts
        pos = torch.arange(n_idx.numel(), device=dev) - offsets[u_idx]
        width = int(counts.max()) if n_idx.numel() else 0
        z = torch.zeros(m, width, d, dtype=torch.float64, device=dev)
        z[u_idx, pos] = (x[n_idx] - means[u_idx]) * r.sqrt()[:, None]
        covs = torch.bmm(z.transpose(1, 2), z) / rs.clamp_min(1e-300)[:, None, None]
        idx = torch.nonzero(has).flatten()
        if idx.numel():
            lams[idx], comps[idx], s2s[idx], lead_vec[idx], lead_val[idx] = ppca_from_covariances(
                covs[idx], q, self.reg
            )
        self.means_ = means
        self.components_ = comps
        self.explained_variance_ = lams
        self.noise_variance_ = s2s
        self.weights_ = nk / n
        self._lead = (lead_vec, lead_val)
        self._to_numpy()

    def _after_m_step(self, x: torch.Tensor) -> None:
        """Remove units with prior < (q + 2)/N and split the largest, keeping m (P1 §3.4)."""
        if not self.split or self.n_units < 2:
            return
        lead_vec, lead_val = (a.cpu().numpy() for a in self._lead)
        self.n_splits_ += split_weak_units(
            self.weights_,
            self.means_,
            (self.components_, self.explained_variance_, self.noise_variance_),
            lead_vec,
            lead_val,
            threshold=(self.n_components + 2) / x.shape[0],
        )

    def _to_numpy(self) -> None:
        for name in ("means_", "weights_", "components_", "explained_variance_", "noise_variance_"):
            v = getattr(self, name)
            if isinstance(v, torch.Tensor):
                setattr(self, name, v.cpu().numpy().copy())


def ppca_from_covariances(
    covs: torch.Tensor, q: int, reg: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The closed-form PPCA M-step of units with weighted covariances ``covs`` (k, d, d).

    Returns:
        ``(Λ (k, q), U (k, d, q), σ² (k,), leading eigenvector (k, d), its eigenvalue (k,))``:
        the q leading eigenpairs (eigenvalues floored at ``reg``), σ² the mean of the d − q
        others (``reg`` when q = d), and Λ floored at σ².
    """
    d = covs.shape[-1]
    evals, evecs = torch.linalg.eigh(covs)  # ascending
    evals = evals.flip(-1).clamp_min(reg)
    evecs = evecs.flip(-1)
    if q < d:
        s2 = evals[:, q:].mean(-1).clamp_min(reg)
    else:
        s2 = torch.full_like(evals[:, 0], reg)
    lams = torch.maximum(evals[:, :q], s2[:, None])
    return lams, evecs[:, :, :q], s2, evecs[:, :, 0], evals[:, 0]


def split_weak_units(
    weights: np.ndarray,
    means: np.ndarray,
    subspaces: tuple[np.ndarray, ...],
    lead_vec: np.ndarray,
    lead_val: np.ndarray,
    threshold: float,
) -> int:
    """P1's remove-and-split on one mixture's parameters, in place; returns the splits done.

    While a unit's prior is below ``threshold`` ((q + 2)/N), the weakest such unit is removed
    and the unit with the largest prior is split in two along its leading axis (module
    docstring); stops when splitting would only make another unit below the threshold.

    Args:
        weights: (m,) priors.
        means: (m, d) centres.
        subspaces: the per-unit arrays a split copies from the parent (U, Λ, σ²), each (m, ...).
        lead_vec: (m, d) leading eigenvector of each unit's covariance.
        lead_val: (m,) its eigenvalue.
        threshold: the smallest prior a unit may keep.
    """
    splits = 0
    for _ in range(weights.shape[0]):
        low = np.flatnonzero(weights < threshold)
        if low.size == 0:
            break
        dead = int(low[np.argmin(weights[low])])
        order = np.argsort(-weights)
        big = int(order[0] if order[0] != dead else order[1])
        if weights[big] / 2 < threshold:
            break  # splitting would only create another unit below the threshold
        off = SPLIT_OFFSET * math.sqrt(lead_val[big]) * lead_vec[big]
        for arr in subspaces:
            arr[dead] = arr[big]
        means[dead] = means[big] - off
        means[big] = means[big] + off
        weights[big] /= 2
        weights[dead] = weights[big]
        lead_vec[dead], lead_val[dead] = lead_vec[big], lead_val[big]
        splits += 1
    return splits
