"""Goal-directed action selection by optimisation over a chain of forward models (P2 §2.6, §3.2).

The goal is a value ``t_k`` (px) in one sector ``k``. For a chain of ``n`` links the free
parameters are the ``2n`` wheel speeds (mm/s); the cost of a command sequence is

    (o_k − t_k)²  +  w_v · Σ_links,wheels max(0, |v| − v_max)²
                  +  w_o · Σ_links 1..n, sectors max(0, d_min − o_i)²

where ``o`` are the chain's predictions: the first penalty keeps speeds inside the ±60 mm/s of
the training data (beyond it the network extrapolates), the second punishes predicted poses too
close to the obstacles, i.e. any predicted sector distance below ``d_min`` px (P2 §2.6 says only
"too close"; by default ``d_min`` is the smallest sector value of the training data, so that no
plan leads the model outside what it has seen; the experiments and the CLI pass the exploration
protocol's own too-close thresholds instead). All three are pure batched functions.

:func:`plan_goal` grows the chain from one link until the predicted value is within 0.5 px of
the goal (the resolution limit), restarting the optimisation from zero speeds for each length.
Three optimisers sit behind one interface, ``minimize(objective, x0, rng) -> OptimizeResult``,
where ``objective`` maps a batch of sequences [B, n, 2] to costs [B] and is all they see:

* :class:`FastAnnealing`: Carter's (1994) fast simulated annealing (Szu & Hartley 1987);
* :class:`Powell`: Powell's conjugate-direction method (SciPy, fractional tolerance 1e-4);
* :class:`CrossEntropy`: a batched cross-entropy method, a modern sampling baseline.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.optimize
import torch

from anticipation._seeding import SeedLike, resolve_rng
from anticipation.errors import ConfigError
from anticipation.simulate.chain import Chain, ForwardModel

Objective = Callable[[np.ndarray], np.ndarray]
"""A batched cost: sequences [B, n, 2] (mm/s) -> costs [B]."""

V_MAX = 60.0
"""Largest wheel speed of the training data (P2 §2.2), mm/s."""


# ---------------------------------------------------------------------------- cost terms
def speed_penalty(commands: Any, v_max: float = V_MAX) -> Any:
    """Squared excess of wheel speeds beyond ``±v_max``, summed per sequence.

    Works on NumPy arrays and torch tensors alike (the result has the input's type).

    Args:
        commands: [B, n, 2] mm/s.
        v_max: allowed magnitude, mm/s (default 60, the training range).

    Returns:
        [B] in (mm/s)²; zero when every speed is inside the range.
    """
    excess = (abs(commands) - v_max).clip(min=0.0)
    return (excess**2).sum(axis=(1, 2))


def proximity_penalty(predicted: Any, min_distance_px: Any) -> Any:
    """Squared shortfall of predicted sector distances below ``min_distance_px``.

    Works on NumPy arrays and torch tensors alike (the result has the input's type).

    Args:
        predicted: chain output [B, n + 1, D] px; index 0 (the observation) is ignored since no
            command can change it.
        min_distance_px: scalar or [D] px; ``None`` disables the term.

    Returns:
        [B] in px²; zero when no predicted pose comes too close.
    """
    if min_distance_px is None:
        return 0.0 * predicted[:, 0, 0]
    d_min = np.asarray(min_distance_px, dtype=np.float64)
    if isinstance(predicted, torch.Tensor):
        d_min = torch.as_tensor(d_min, dtype=predicted.dtype)
    short = (d_min - predicted[:, 1:, :]).clip(min=0.0)
    return (short**2).sum(axis=(1, 2))


@dataclass(frozen=True)
class GoalTerms:
    """The parts of the goal cost for a batch of sequences (all NumPy, batch first).

    Attributes:
        cost: [B] total cost.
        error: [B] squared goal error (o_k − t_k)², px².
        speed: [B] unweighted speed penalty, (mm/s)².
        proximity: [B] unweighted proximity penalty, px².
        predicted: [B, n + 1, D] chain output, px.
    """

    cost: np.ndarray
    error: np.ndarray
    speed: np.ndarray
    proximity: np.ndarray
    predicted: np.ndarray


@dataclass
class GoalObjective:
    """The goal cost of P2 §2.6 over batched command sequences.

    Args:
        chain: the chain of forward models.
        start: the current observation [D] px.
        sector: goal sector index ``k`` (0-based).
        target: goal value ``t_k`` px.
        v_max: speed limit of the speed penalty, mm/s (default 60).
        speed_weight: weight ``w_v`` of the speed penalty, px²/(mm/s)² (default 1).
        min_distance_px: ``d_min`` of the proximity penalty, scalar or [D] px; ``None`` disables.
        proximity_weight: weight ``w_o`` of the proximity penalty (default 10: a shortfall of
            1 px costs as much as a goal error of about 3 px; P2 gives no value).
    """

    chain: Chain
    start: Any
    sector: int
    target: float
    v_max: float = V_MAX
    speed_weight: float = 1.0
    min_distance_px: Any = None
    proximity_weight: float = 10.0
    n_evals: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        self.start = np.asarray(self.start, dtype=np.float64)
        dim = int(self.start.shape[-1])
        if self.start.ndim != 1:
            raise ConfigError(f"start must be one observation (D,); got {tuple(self.start.shape)}")
        if not 0 <= int(self.sector) < dim:
            raise ConfigError(f"sector must be an int in [0, {dim - 1}]; got {self.sector!r}")
        if not math.isfinite(float(self.target)):
            raise ConfigError(f"target must be a finite number of px; got {self.target!r}")
        for name in ("v_max", "speed_weight", "proximity_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name} must be a float in [0, inf); got {value!r}")

    def evaluate(self, sequences: Any) -> GoalTerms:
        """All cost terms for sequences [B, n, 2] (or [n, 2]) in mm/s."""
        c = np.asarray(sequences, dtype=np.float64)
        if c.ndim == 2:
            c = c[None]
        pred = np.asarray(self.chain.rollout(self.start, c))
        err = (pred[:, -1, self.sector] - float(self.target)) ** 2
        spd = speed_penalty(c, self.v_max)
        prox = proximity_penalty(pred, self.min_distance_px)
        cost = err + self.speed_weight * spd + self.proximity_weight * prox
        self.n_evals += int(c.shape[0])
        return GoalTerms(cost, err, spd, prox, pred)

    def __call__(self, sequences: np.ndarray) -> np.ndarray:
        """Total cost [B] for sequences [B, n, 2]."""
        return self.evaluate(sequences).cost


# ---------------------------------------------------------------------------- optimisers
@dataclass(frozen=True)
class OptimizeResult:
    """The best point an optimiser found.

    Attributes:
        x: best sequence, same shape as ``x0`` ([n, 2] mm/s for a goal).
        cost: its cost.
        n_evals: objective evaluations used (sequences, not calls).
    """

    x: np.ndarray
    cost: float
    n_evals: int


class Optimizer(Protocol):
    """What :func:`plan_goal` needs from an optimiser."""

    def minimize(self, objective: Objective, x0: np.ndarray, rng: np.random.Generator) -> Any:
        """Minimise ``objective`` from ``x0``; return an :class:`OptimizeResult`."""
        ...


class _Counted:
    """Wrap an objective on flat points [B, d] and count evaluations."""

    def __init__(self, objective: Objective, shape: tuple[int, ...]) -> None:
        self.objective = objective
        self.shape = shape
        self.n_evals = 0

    def __call__(self, flat: np.ndarray) -> np.ndarray:
        flat = np.atleast_2d(flat)
        self.n_evals += flat.shape[0]
        costs = np.asarray(self.objective(flat.reshape((flat.shape[0], *self.shape))))
        return costs.astype(np.float64).reshape(flat.shape[0])


def _check_positive(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ConfigError(
                f"The {name!r} parameter of {owner} must be a positive number. Got {value!r} "
                "instead."
            )


class FastAnnealing:
    """Carter's (1994) fast simulated annealing with Cauchy steps and a melt phase (P2 §2.6).

    Every move adds ``ρ · T · tan(U(−π/2, π/2))`` to each coordinate (a Cauchy step whose
    width grows with the temperature ``T``). The run has three parts, as in Carter's
    ``SimAnneal`` class:

    1. *melt*: starting from ``t0``, raise ``T`` by ``dt`` per iteration; each iteration jumps
       ``x`` by one step, lets it settle (*equilibrate*: up to ``dwell`` greedy downhill
       proposals, stopped early after 10 consecutive proposals that were rejected or improved
       the cost by less than 10 %), then compares the cost with the previous iteration's; the
       melt ends at a phase transition, when the cost jumps by more than ``jump`` times the
       previous increase. The temperature reached becomes ``T0``.
    2. *anneal*: after settling with ``10 · dwell`` proposals, for ``i = 0 … max_iter − 1`` use
       ``T = T0 / (1 + tscale · i)``, settle with ``dwell`` proposals, then make one Metropolis
       move (accepted with probability ``exp(−Δ / (K T))`` if uphill).
    3. a final settling with ``10 · dwell`` proposals. The best point ever seen is returned.

    P2 keeps Carter's defaults except the learning rate ``ρ = 0.1`` and ``dwell = 20 × (number of
    free parameters)``. Two implementation choices: ``x0``'s own cost is evaluated first (Carter
    starts from an infinite cost), and the settling proposals are evaluated ``block`` at a time
    (speculatively, from the same point); proposals drawn after an accepted one in the same
    block are discarded and redrawn, so the sequence of accepted moves follows the same
    distribution as one-at-a-time evaluation, only faster.

    Args:
        learning_rate: ``ρ`` (P2: 0.1; Carter's default 0.5).
        dwell_per_parameter: settling proposals per temperature per free parameter (P2: 20).
        t0: starting temperature of the melt (default 0).
        dt: temperature increase per melt iteration (default 0.1).
        tscale: ``0.1`` in ``T = T0 / (1 + 0.1 i)``.
        max_iter: iterations of the melt and of the anneal (Carter's ``maxit``, default 400).
        jump: phase-transition factor of the melt (default 100).
        boltzmann: Boltzmann constant ``K`` of the Metropolis rule (default 1).
        block: proposals evaluated per objective call while settling (default 16).
    """

    def __init__(
        self,
        *,
        learning_rate: float = 0.1,
        dwell_per_parameter: int = 20,
        t0: float = 0.0,
        dt: float = 0.1,
        tscale: float = 0.1,
        max_iter: int = 400,
        jump: float = 100.0,
        boltzmann: float = 1.0,
        block: int = 16,
    ) -> None:
        _check_positive(
            "FastAnnealing",
            learning_rate=learning_rate,
            dwell_per_parameter=dwell_per_parameter,
            dt=dt,
            tscale=tscale,
            max_iter=max_iter,
            jump=jump,
            boltzmann=boltzmann,
            block=block,
        )
        if not (math.isfinite(t0) and t0 >= 0):
            raise ConfigError(f"The 't0' parameter of FastAnnealing must be >= 0. Got {t0!r}.")
        self.learning_rate = learning_rate
        self.dwell_per_parameter = int(dwell_per_parameter)
        self.t0 = t0
        self.dt = dt
        self.tscale = tscale
        self.max_iter = int(max_iter)
        self.jump = jump
        self.boltzmann = boltzmann
        self.block = int(block)

    def minimize(self, objective: Objective, x0: np.ndarray, rng: np.random.Generator) -> Any:
        """Minimise ``objective`` from ``x0`` (any shape; ``objective`` gets [B, *x0.shape])."""
        x0 = np.asarray(x0, dtype=np.float64)
        f = _Counted(objective, x0.shape)
        state = _AnnealState(self, f, x0.ravel().copy(), rng)
        dwell = self.dwell_per_parameter * x0.size
        t_melt = state.melt(self.t0, dwell)
        state.anneal(t_melt, dwell)
        return OptimizeResult(state.xbest.reshape(x0.shape), float(state.ybest), f.n_evals)


class _AnnealState:
    """Mutable state of one :class:`FastAnnealing` run (x, its cost, the best so far)."""

    def __init__(
        self, cfg: FastAnnealing, f: _Counted, x: np.ndarray, rng: np.random.Generator
    ) -> None:
        self.cfg, self.f, self.rng = cfg, f, rng
        self.x = x
        self.y = float(f(x)[0])
        self.xbest, self.ybest = x.copy(), self.y

    def _steps(self, t: float, k: int) -> np.ndarray:
        u = self.rng.uniform(-math.pi / 2, math.pi / 2, size=(k, self.x.size))
        return self.cfg.learning_rate * t * np.tan(u)

    def _keep_best(self, x: np.ndarray, y: float) -> None:
        if y < self.ybest:
            self.xbest, self.ybest = x.copy(), y

    def equilibrate(self, t: float, n: int) -> None:
        """Up to ``n`` greedy proposals at temperature ``t``; stop after 10 quiet ones."""
        done, quiet = 0, 0
        while done < n:
            k = min(self.cfg.block, n - done)
            proposals = self.x + self._steps(t, k)
            costs = self.f(proposals)
            for j in range(k):
                done += 1
                change = costs[j] - self.y
                if change < 0.0:
                    self.x, self.y = proposals[j], float(costs[j])
                    self._keep_best(self.x, self.y)
                    rel = abs(change) / self.y if self.y != 0.0 else abs(change)
                    quiet = quiet + 1 if rel < 0.10 else 0
                    if quiet > 9:
                        return
                    break  # the rest of the block was drawn around the old point
                quiet += 1
                if quiet > 9:
                    return

    def melt(self, t0: float, dwell: int) -> float:
        """Raise the temperature until the cost jumps; return the temperature reached."""
        cfg = self.cfg
        t, change, previous, armed = t0, 0.0, 0.0, False
        for i in range(cfg.max_iter):
            if i > 0 and change > 0.0:
                previous, armed = change, True
            t += cfg.dt
            self.x = self.x + self._steps(t, 1)[0]
            # As in Carter's code, self.y still holds the cost before the jump while settling.
            self.equilibrate(t, dwell)
            y_new = float(self.f(self.x)[0])
            change = y_new - self.y
            self._keep_best(self.x, y_new)
            self.y = y_new
            if armed and change > cfg.jump * previous:
                break
        return t

    def anneal(self, t0: float, dwell: int) -> None:
        """Cool as ``T = T0 / (1 + tscale i)`` with Metropolis moves between settlings."""
        cfg = self.cfg
        self.equilibrate(t0, 10 * dwell)
        t = t0
        for i in range(cfg.max_iter):
            t = t0 / (1.0 + i * cfg.tscale)
            self.equilibrate(t, dwell)
            x_new = self.x + self._steps(t, 1)[0]
            y_new = float(self.f(x_new)[0])
            if y_new <= self.y:
                self.x, self.y = x_new, y_new
                self._keep_best(self.x, self.y)
            elif t > 0 and math.exp(-(y_new - self.y) / (cfg.boltzmann * t)) > self.rng.random():
                self.x, self.y = x_new, y_new
        self.equilibrate(t, 10 * dwell)


class Powell:
    """Powell's conjugate-direction method, SciPy's ``minimize(method="Powell")`` (P2 §2.6).

    P2 used the *Numerical Recipes* routine with a fractional tolerance of the function value of
    1e-4; SciPy's ``ftol`` is the same relative criterion. Gradient-free, local.

    Args:
        ftol: fractional tolerance of the cost (P2: 1e-4).
        xtol: tolerance of the line searches, in mm/s (SciPy's default 1e-4).
        max_evals: cap on objective evaluations (``None``: SciPy's default, 1000 per parameter).
    """

    def __init__(self, *, ftol: float = 1e-4, xtol: float = 1e-4, max_evals: int | None = None):
        _check_positive("Powell", ftol=ftol, xtol=xtol)
        if max_evals is not None:
            _check_positive("Powell", max_evals=max_evals)
        self.ftol, self.xtol, self.max_evals = ftol, xtol, max_evals

    def minimize(self, objective: Objective, x0: np.ndarray, rng: np.random.Generator) -> Any:
        """Minimise from ``x0``; ``rng`` is unused (the method is deterministic)."""
        x0 = np.asarray(x0, dtype=np.float64)
        f = _Counted(objective, x0.shape)
        options: dict[str, Any] = {"ftol": self.ftol, "xtol": self.xtol}
        if self.max_evals is not None:
            options["maxfev"] = int(self.max_evals)
        res = scipy.optimize.minimize(
            lambda v: float(f(v)[0]), x0.ravel(), method="Powell", options=options
        )
        return OptimizeResult(np.asarray(res.x).reshape(x0.shape), float(res.fun), f.n_evals)


class CrossEntropy:
    """A batched cross-entropy method: sample, keep the elite, refit a diagonal Gaussian.

    Each iteration draws ``population`` sequences from N(mean, std²) (clipped to ``±bound``, the
    training speed range), evaluates them in one batched objective call, and refits mean and
    standard deviation to the ``elite_fraction`` best (with ``smoothing`` toward the old values).
    Starts at ``x0`` (zeros for a goal) with ``init_std``; stops after ``iterations`` or when
    every std is below ``min_std``. Returns the best sequence ever evaluated.

    **Execution noise** (``execution_noise_mm_s`` > 0, off by default). The robot does not run
    the commanded speeds exactly (P1 §5: about ±6 mm/s on the Pioneer 2-AT), so a sequence
    whose *predicted* outcome hits the goal may be one whose outcome is sensitive to the speed
    error. With a noise level σ the method ranks sequences by their expected cost under
    Gaussian speed errors of σ per wheel and link, estimated on ``noise_samples`` perturbations
    drawn once per call (common random numbers, so the ranking is deterministic within a run),
    among the sequences whose nominal cost is at most ``nominal_cap`` (a penalty of 100 × the
    excess): the goal is still reached in prediction, and of the ways to reach it the one the
    noise disturbs least is chosen. Only the objective is used, as for every optimiser here.
    Measured (P2 Table 1 at paper scale, seed 0, 8 × 100 runs, σ = 2.62 mm/s, the speed error
    measured in the p2-train data): the final squared goal error in the world fell from
    0.95 ± 0.06 px² (σ = 0) to 0.81 ± 0.06 px², exact hits rose from 47.1 % to 50.9 % and
    within one pixel from 73.8 % to 78.5 %, with 1.92 links on average instead of 1.96 (each
    change about 1.5–2 standard errors of the difference; the runs differ in goals and noise).

    Args:
        population: sequences per iteration (default 128).
        elite_fraction: share refitted to (default 0.1).
        iterations: maximum iterations (default 30).
        init_std: initial standard deviation, mm/s (default 30).
        min_std: stop when all stds are below this, mm/s (default 0.01).
        smoothing: weight of the old mean/std in the update, in [0, 1) (default 0.1).
        bound: samples are clipped to ``[−bound, bound]`` mm/s (default 60).
        execution_noise_mm_s: σ of the speed error to plan against, mm/s (default 0: plain
            CEM on the nominal cost).
        noise_samples: perturbations per sequence when ``execution_noise_mm_s`` > 0 (16).
        nominal_cap: nominal cost accepted as reaching the goal when planning against noise
            (default 0.2 px², just inside :func:`plan_goal`'s 0.5 px = 0.25 px² tolerance).
    """

    def __init__(
        self,
        *,
        population: int = 128,
        elite_fraction: float = 0.1,
        iterations: int = 30,
        init_std: float = 30.0,
        min_std: float = 0.01,
        smoothing: float = 0.1,
        bound: float = V_MAX,
        execution_noise_mm_s: float = 0.0,
        noise_samples: int = 16,
        nominal_cap: float = 0.2,
    ) -> None:
        _check_positive(
            "CrossEntropy",
            population=population,
            iterations=iterations,
            init_std=init_std,
            min_std=min_std,
            bound=bound,
            noise_samples=noise_samples,
            nominal_cap=nominal_cap,
        )
        if not (math.isfinite(execution_noise_mm_s) and execution_noise_mm_s >= 0):
            raise ConfigError(
                "The 'execution_noise_mm_s' parameter of CrossEntropy must be a number >= 0 "
                f"(mm/s). Got {execution_noise_mm_s!r} instead."
            )
        if not 0 < elite_fraction <= 1:
            raise ConfigError(
                f"The 'elite_fraction' parameter of CrossEntropy must be in (0, 1]. Got "
                f"{elite_fraction!r} instead."
            )
        if not 0 <= smoothing < 1:
            raise ConfigError(
                f"The 'smoothing' parameter of CrossEntropy must be in [0, 1). Got {smoothing!r} "
                "instead."
            )
        self.population = int(population)
        self.elite_fraction = elite_fraction
        self.iterations = int(iterations)
        self.init_std = init_std
        self.min_std = min_std
        self.smoothing = smoothing
        self.bound = bound
        self.execution_noise_mm_s = float(execution_noise_mm_s)
        self.noise_samples = int(noise_samples)
        self.nominal_cap = float(nominal_cap)

    def _ranking(self, f: _Counted, size: int, rng: np.random.Generator) -> Objective:
        """The cost that ranks flat points [B, size]: nominal, or expected under speed noise."""
        if self.execution_noise_mm_s == 0.0:
            return f
        k = self.noise_samples
        eps = self.execution_noise_mm_s * rng.standard_normal((k, size))

        def expected(flat: np.ndarray) -> np.ndarray:
            flat = np.atleast_2d(flat)
            b = flat.shape[0]
            both = np.concatenate([flat, (flat[:, None, :] + eps[None]).reshape(b * k, size)])
            costs = f(both)
            nominal, perturbed = costs[:b], costs[b:].reshape(b, k)
            return perturbed.mean(axis=1) + 100.0 * np.maximum(0.0, nominal - self.nominal_cap)

        return expected

    def minimize(self, objective: Objective, x0: np.ndarray, rng: np.random.Generator) -> Any:
        """Minimise from the initial mean ``x0``; the returned cost is the nominal one."""
        x0 = np.asarray(x0, dtype=np.float64)
        f = _Counted(objective, x0.shape)
        rank = self._ranking(f, x0.size, rng)
        mean = x0.ravel().copy()
        std = np.full_like(mean, self.init_std)
        n_elite = max(1, int(round(self.elite_fraction * self.population)))
        best_x, best_y = mean.copy(), float(rank(mean)[0])
        for _ in range(self.iterations):
            samples = mean + std * rng.standard_normal((self.population, mean.size))
            samples = np.clip(samples, -self.bound, self.bound)
            costs = rank(samples)
            order = np.argsort(costs, kind="stable")
            if costs[order[0]] < best_y:
                best_x, best_y = samples[order[0]].copy(), float(costs[order[0]])
            elite = samples[order[:n_elite]]
            a = self.smoothing
            mean = a * mean + (1 - a) * elite.mean(0)
            std = a * std + (1 - a) * elite.std(0)
            if np.all(std < self.min_std):
                break
        if rank is not f:
            best_y = float(f(best_x[None])[0])
        return OptimizeResult(best_x.reshape(x0.shape), best_y, f.n_evals)


OPTIMIZERS: dict[str, Callable[[], Any]] = {
    "anneal": FastAnnealing,
    "powell": Powell,
    "cem": CrossEntropy,
}
"""The optimisers by CLI name, each built with its P2 defaults."""


def make_optimizer(name: str) -> Any:
    """Return the optimiser called ``name`` (``anneal``, ``powell`` or ``cem``)."""
    if name not in OPTIMIZERS:
        raise ConfigError(
            f"unknown optimisation method {name!r}; choose one of {', '.join(OPTIMIZERS)}"
        )
    return OPTIMIZERS[name]()


# ---------------------------------------------------------------------------- link growing
@dataclass(frozen=True)
class GoalPlan:
    """The result of :func:`plan_goal`.

    Attributes:
        commands: [n, 2] wheel speeds in mm/s, clipped to ``±v_max`` (what is to be executed).
        predicted: [n + 1, D] chain output for ``commands``, px (index 0 is the observation).
        found: whether the predicted goal-sector value is within the tolerance.
        n_links: ``n``.
        error_px: predicted goal-sector value minus target, px.
        n_evals: objective evaluations over all chain lengths tried.
        attempts: one dict per chain length tried (``n_links``, ``cost``, ``error_px``,
            ``n_evals``).
    """

    commands: np.ndarray
    predicted: np.ndarray
    found: bool
    n_links: int
    error_px: float
    n_evals: int
    attempts: list[dict[str, Any]]


def plan_goal(
    model: ForwardModel | Chain,
    start: Any,
    sector: int,
    target: float,
    optimizer: Any,
    *,
    seed: SeedLike = None,
    max_links: int = 8,
    tolerance_px: float = 0.5,
    v_max: float = V_MAX,
    speed_weight: float = 1.0,
    min_distance_px: Any = "auto",
    proximity_weight: float = 10.0,
) -> GoalPlan:
    """Find a command sequence whose predicted sector ``sector`` reaches ``target`` (P2 §2.6).

    For ``n = 1, 2, …, max_links``: minimise the goal cost over ``n`` links starting from zero
    speeds; clip the result to ``±v_max``; stop as soon as the predicted value is within
    ``tolerance_px`` of the target. If no length succeeds, the lowest-cost attempt is returned
    with ``found=False``.

    Args:
        model: a forward model (wrapped in a :class:`Chain`) or a chain.
        start: the current observation [D] px.
        sector: goal sector ``k``.
        target: goal value ``t_k`` px.
        optimizer: an object with ``minimize(objective, x0, rng)`` (see :data:`OPTIMIZERS`).
        seed: int or generator for the stochastic optimisers.
        max_links: longest chain tried (default 8; P2 does not state one).
        tolerance_px: success criterion (P2: 0.5 px, the resolution limit).
        v_max: speed limit, mm/s (default 60).
        speed_weight: weight of the speed penalty.
        min_distance_px: ``d_min`` of the proximity penalty; ``"auto"`` (default) uses the
            smallest training sensor value of a model that has ``sensor_min_``, else none;
            ``None`` disables the penalty.
        proximity_weight: weight of the proximity penalty (default 10).

    Returns:
        A :class:`GoalPlan`.
    """
    chain = model if isinstance(model, Chain) else Chain(model)
    if not (isinstance(max_links, int) and max_links >= 1):
        raise ConfigError(f"max_links must be an int >= 1; got {max_links!r}")
    if not (math.isfinite(tolerance_px) and tolerance_px > 0):
        raise ConfigError(f"tolerance_px must be a positive number of px; got {tolerance_px!r}")
    if isinstance(min_distance_px, str):
        if min_distance_px != "auto":
            raise ConfigError(
                f"min_distance_px must be a number, an array, None or 'auto'; got "
                f"{min_distance_px!r}"
            )
        lows = getattr(chain.model, "sensor_min_", None)
        min_distance_px = None if lows is None else float(np.min(lows))
    rng = resolve_rng(seed)
    objective = GoalObjective(
        chain,
        start,
        sector,
        target,
        v_max=v_max,
        speed_weight=speed_weight,
        min_distance_px=min_distance_px,
        proximity_weight=proximity_weight,
    )
    attempts: list[dict[str, Any]] = []
    best: Any = None
    total = 0
    for n in range(1, max_links + 1):
        res = optimizer.minimize(objective, np.zeros((n, 2)), rng)
        total += res.n_evals
        commands = np.clip(np.asarray(res.x, dtype=np.float64), -v_max, v_max)
        terms = objective.evaluate(commands[None])
        predicted = terms.predicted[0]
        error = float(predicted[-1, sector] - target)
        cost = float(terms.cost[0])
        attempts.append(
            {"n_links": n, "cost": cost, "error_px": error, "n_evals": int(res.n_evals)}
        )
        if best is None or cost < best[0]:
            best = (cost, commands, predicted, error)
        if abs(error) <= tolerance_px:
            return GoalPlan(commands, predicted, True, n, error, total, attempts)
    _, commands, predicted, error = best  # max_links >= 1, so at least one attempt exists
    return GoalPlan(commands, predicted, False, len(commands), error, total, attempts)
