"""Neural Gas vector quantisation (Martinetz, Berkovich & Schulten 1993), P1's mixture initialiser.

For t = 0 … t_max − 1 a random training point x is drawn, the m centres are ranked by their
distance to x (k = 0 for the closest) and every centre moves towards x::

    c_k ← c_k + ε(t) · exp(−k / ϱ(t)) · (x − c_k)
    ε(t) = ε_i (ε_f / ε_i)^(t / t_max),   ϱ(t) = ϱ_i (ϱ_f / ϱ_i)^(t / t_max)

Hoffmann's thesis (2005, ch. 3) uses ϱ_i = 0.1·m, ϱ_f = 0.0001, ε_i = 0.5, ε_f = 0.05 and
t_max = 3 000·m; these are the defaults (``t_max_per_unit`` = 3 000). Centres start at distinct
random training points.

:func:`neural_gas_many` runs many independent problems in lock step (one per tile of the patch
denoiser: 100 problems with their own data, m, schedule and t_max), vectorised over the problems;
:class:`NeuralGas` is the estimator for one problem and gives the same numbers as
``neural_gas_many`` with that single problem.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from tqdm.auto import tqdm

from anticipation._estimator import Estimator, InstanceOf, Interval
from anticipation._seeding import resolve_rng
from anticipation.errors import ConfigError


def neural_gas_many(
    data: Sequence[np.ndarray],
    n_units: Sequence[int],
    rng: np.random.Generator,
    *,
    t_max_per_unit: float = 3000.0,
    rho_initial_per_unit: float = 0.1,
    rho_final: float = 1e-4,
    eps_initial: float = 0.5,
    eps_final: float = 0.05,
    block: int = 2048,
    progress: bool | None = None,
) -> list[np.ndarray]:
    """Run Neural Gas on several independent data sets at once.

    Args:
        data: K arrays (N_k, d), float; problems with N_k = 0 or n_units[k] = 0 are skipped
            (their result is an empty (0, d) array).
        n_units: m_k for each problem (at most N_k).
        rng: the random stream (initial centres, then the sample order, drawn in blocks).
        t_max_per_unit: t_max_k = round(t_max_per_unit · m_k) adaptation steps (thesis: 3 000).
        rho_initial_per_unit: ϱ_i = rho_initial_per_unit · m_k (thesis: 0.1).
        rho_final: ϱ_f (thesis: 0.0001).
        eps_initial: ε_i (thesis: 0.5).
        eps_final: ε_f (thesis: 0.05).
        block: steps whose random samples are drawn at once (memory only).
        progress: show a progress bar (``None``: only on a terminal).

    Returns:
        K arrays of centres (m_k, d), float64.
    """
    k_all = len(data)
    if len(n_units) != k_all:
        raise ConfigError(f"neural_gas_many: {k_all} data sets but {len(n_units)} unit counts")
    d = next((x.shape[1] for x in data if x.ndim == 2), 0)
    live = [k for k in range(k_all) if data[k].shape[0] > 0 and n_units[k] > 0]
    out = [np.zeros((0, d)) for _ in range(k_all)]
    if not live:
        return out
    for k in live:
        if n_units[k] > data[k].shape[0]:
            raise ConfigError(
                f"neural_gas_many: problem {k} asks for {n_units[k]} units but has only "
                f"{data[k].shape[0]} points; allowed 1..{data[k].shape[0]}"
            )
    m = np.array([n_units[k] for k in live])
    n = np.array([data[k].shape[0] for k in live])
    m_max = int(m.max())
    c = np.zeros((len(live), m_max, d))
    for row, k in enumerate(live):
        c[row, : m[row]] = data[k][rng.choice(n[row], size=m[row], replace=False)]
    t_max = np.maximum(np.round(t_max_per_unit * m).astype(np.int64), 1)
    rho_i = rho_initial_per_unit * m
    unit_ok = np.arange(m_max)[None, :] < m[:, None]
    pad = np.where(unit_ok, 0.0, np.inf)
    total = int(t_max.max())
    bar = tqdm(total=total, desc="neural gas", disable=None if progress is None else not progress)
    rows = np.arange(len(live))
    for t0 in range(0, total, block):
        steps = min(block, total - t0)
        picks = (rng.random((steps, len(live))) * n[None, :]).astype(np.int64)
        for s in range(steps):
            t = t0 + s
            running = t < t_max
            frac = t / t_max
            eps = eps_initial * (eps_final / eps_initial) ** frac
            rho = rho_i * (rho_final / rho_i) ** frac
            x = np.stack([data[k][picks[s, row]] for row, k in enumerate(live)])
            diff = x[:, None, :] - c
            dist = np.einsum("kmd,kmd->km", diff, diff) + pad
            rank = np.argsort(np.argsort(dist, axis=1), axis=1)
            h = np.exp(-rank / rho[:, None]) * (eps * running)[:, None]
            h[~unit_ok] = 0.0
            c += h[:, :, None] * diff
        bar.update(steps)
    bar.close()
    del rows
    for row, k in enumerate(live):
        out[k] = c[row, : m[row]].copy()
    return out


class NeuralGas(Estimator):
    """Neural Gas vector quantiser for one data set (Martinetz et al. 1993; thesis schedule).

    Args:
        n_units: number of centres m.
        t_max_per_unit: adaptation steps per unit (t_max = t_max_per_unit · m; thesis 3 000).
        rho_initial_per_unit: ϱ_i / m (thesis 0.1).
        rho_final: ϱ_f (thesis 0.0001).
        eps_initial: ε_i (thesis 0.5).
        eps_final: ε_f (thesis 0.05).
        seed: int, NumPy generator or ``None``.
        progress: progress bar (``None``: only on a terminal).

    Attributes:
        cluster_centers_: (m, d) float64 centres.
    """

    _parameter_constraints: ClassVar[dict[str, list]] = {
        "n_units": [Interval(int, 1, None)],
        "t_max_per_unit": [Interval(float, 0, None, closed="neither")],
        "rho_initial_per_unit": [Interval(float, 0, None, closed="neither")],
        "rho_final": [Interval(float, 0, None, closed="neither")],
        "eps_initial": [Interval(float, 0, 1)],
        "eps_final": [Interval(float, 0, 1)],
        "seed": [Interval(int, 0, None), InstanceOf((np.random.Generator,), allow_none=True)],
        "progress": [InstanceOf((bool,), allow_none=True)],
    }

    def __init__(
        self,
        *,
        n_units: int = 10,
        t_max_per_unit: float = 3000.0,
        rho_initial_per_unit: float = 0.1,
        rho_final: float = 1e-4,
        eps_initial: float = 0.5,
        eps_final: float = 0.05,
        seed: int | np.random.Generator | None = 0,
        progress: bool | None = None,
    ) -> None:
        self.n_units = n_units
        self.t_max_per_unit = t_max_per_unit
        self.rho_initial_per_unit = rho_initial_per_unit
        self.rho_final = rho_final
        self.eps_initial = eps_initial
        self.eps_final = eps_final
        self.seed = seed
        self.progress = progress

    def fit(self, x: np.ndarray) -> NeuralGas:
        """Place ``n_units`` centres on the points ``x`` (N, d)."""
        self._validate_params()
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] < self.n_units:
            raise ConfigError(
                f"NeuralGas.fit: x must be (N, d) with N >= n_units={self.n_units}; got {x.shape}"
            )
        (self.cluster_centers_,) = neural_gas_many(
            [x],
            [self.n_units],
            resolve_rng(self.seed),
            t_max_per_unit=self.t_max_per_unit,
            rho_initial_per_unit=self.rho_initial_per_unit,
            rho_final=self.rho_final,
            eps_initial=self.eps_initial,
            eps_final=self.eps_final,
            progress=self.progress,
        )
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Index of the nearest centre for each row of ``x`` (N, d) -> (N,) int64."""
        self._check_is_fitted()
        x = np.asarray(x, dtype=np.float64)
        d2 = ((x[:, None, :] - self.cluster_centers_[None]) ** 2).sum(-1)
        return np.argmin(d2, axis=1)

    def score(self, x: np.ndarray, y: Any = None) -> float:
        """Minus the mean squared distance of the rows of ``x`` (N, d) to their nearest centre.

        The quantisation error with scikit-learn's sign (higher is better; ``KMeans.score`` is
        the same sum, here divided by N so folds of different size compare).

        Args:
            x: data (N, d).
            y: ignored (scikit-learn's signature).
        """
        self._check_is_fitted()
        x = np.asarray(x, dtype=np.float64)
        d2 = ((x[:, None, :] - self.cluster_centers_[None]) ** 2).sum(-1)
        return -float(d2.min(axis=1).mean())
