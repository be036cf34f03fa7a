"""A Tani-lab continuous-time RNN with self-organised initial context states (P3 §II-B).

P3 builds both of its predictors from the CTRNN of its reference [6] (Tani-lab style, e.g.
Yamashita & Tani 2008): leaky-integrator units with time constants, sigmoid activations,
input/output units that carry the sample ``s_t`` and context units that carry the sequence's
internal state. The weights and one initial context potential per training sequence are learned
together by backpropagation through time, so that at the end "each of the stored sequences is
represented by the initial potential of the context neurons" (P3 §II-B.1).

Update equation (one step, ``D`` input/output units, ``C`` context units, ``N = D + C``)::

    h_t     = [x_t ; sigmoid(u_t^c)]                         # (D + C,) inputs of every unit
    u_{t+1} = (1 - 1/tau) * u_t + (1/tau) * (W h_t + b)      # (N,) potentials, tau per unit
    y_{t+1} = sigmoid(u_{t+1}^o)                             # (D,) prediction of s_{t+1}

``tau`` is ``tau_output`` for the D output units and ``tau_context`` for the C context units.
The input is the network's own previous output mixed with the teacher sample,
``x_t = r * y_t + (1 - r) * s_t`` with ``r = closed_loop`` (``r = 1``: pure closed-loop
generation, as used at run time; ``r = 0``: teacher forcing). The run starts from
``u_0^o = logit(s_0)`` (so ``y_0 = s_0``) and ``u_0^c = c^(init)_k``, the learned initial
context potential of sequence ``k``.

Training minimises the mean squared error of ``y_t`` against ``s_t`` over ``t = 1 .. T_k - 1`` of
all sequences by full-batch BPTT (PyTorch autograd through the unrolled loop), with the Adam
step rule; weights, biases and the initial context potentials are the parameters.

Recognition (P3 §II-B.2: "the visual feature predictor recognizes an observed trajectory")
works as in Tani's error regression: the weights are frozen and the initial context potential
of a window of the last ``K`` observations is fitted by gradient descent on the same squared
error, starting from the learned initial state that explains the window best. The fitted state
is then run on past the window in closed loop to predict ``P`` steps ahead.

Everything runs in float64 on the CPU: the networks are tiny, and the self-motion predictor's
small joint increments (a few 1e-3 in normalised units) must be reproduced precisely.
"""

from __future__ import annotations

import hashlib
import os
from numbers import Integral
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from anticipation._estimator import Estimator, InstanceOf, Interval
from anticipation._seeding import SeedLike, resolve_rng, spawn_seed
from anticipation.device import resolve_device
from anticipation.errors import ConfigError, DatasetError, ModelFileError
from anticipation.models.io import load_model_dir, save_model_dir

KIND = "ctrnn"
_EPS = 1e-6
_DTYPE = torch.float64


def _logit(x: torch.Tensor) -> torch.Tensor:
    x = x.clamp(_EPS, 1.0 - _EPS)
    return torch.log(x) - torch.log1p(-x)


def ctrnn_step(
    x: torch.Tensor,
    u: torch.Tensor,
    weights: torch.Tensor,
    bias: torch.Tensor,
    inv_tau: torch.Tensor,
) -> torch.Tensor:
    """One CTRNN update (module docstring), batched.

    Args:
        x: (B, D) inputs of the input/output units.
        u: (B, N) potentials, output units first, then the C context units.
        weights: (N, D + C) weights from ``[x ; sigmoid(u^c)]`` to every unit.
        bias: (N,) biases.
        inv_tau: (N,) ``1 / tau`` per unit.

    Returns:
        (B, N) the potentials at the next step.
    """
    d = x.shape[1]
    h = torch.cat([x, torch.sigmoid(u[:, d:])], dim=1)
    # W h as a broadcast product and sum rather than a BLAS matmul: for these tiny matrices
    # a threaded BLAS call costs far more than the arithmetic (30x on a loaded 2-core machine)
    return u + inv_tau * ((h[:, None, :] * weights).sum(-1) + bias - u)


class CTRNN(Estimator):
    """CTRNN with one learned initial context state per training sequence (P3 §II-B, ref. [6]).

    Args:
        n_context: number of context units C, default 10 (P3 §II-C).
        tau_context: time constant of the context units (steps), default 5.
        tau_output: time constant of the input/output units (steps), default 2.
        closed_loop: ratio ``r`` of the network's own output in its input during training
            and recognition, in [0, 1], default 1 (closed loop).
        n_epochs: full-batch BPTT epochs, default 3000.
        learning_rate: Adam step size, default 0.01.
        init_context_std: standard deviation of the random initial context potentials before
            training, default 1 (they must differ, since sequences may share their first sample).
        seed: seed (int or Generator) of the weight and initial-state initialisation.
        progress: show a tqdm bar (``None``: only on a terminal).

    Attributes:
        weights_: (N, D + C) float64 tensor.
        bias_: (N,) float64 tensor.
        initial_context_: (S, C) learned initial context potentials, one per training sequence.
        first_samples_: (S, D) the first sample of each training sequence (generation starts
            there).
        n_io_: D, the number of input/output units.
        loss_curve_: training MSE per epoch.
        data_hash_: content hash of the training sequences.

    Example:
        >>> import numpy as np
        >>> seqs = [np.linspace([0.5, 0.5], [0.5 + d, 0.5], 6) for d in (0.0, 0.1, -0.1)]
        >>> net = CTRNN(n_epochs=50, progress=False, seed=0).fit(seqs)
        >>> net.generate([1], n_steps=5).shape
        (1, 6, 2)
    """

    _parameter_constraints = {
        "n_context": [Interval(int, 1, None)],
        "tau_context": [Interval(float, 1.0, None)],
        "tau_output": [Interval(float, 1.0, None)],
        "closed_loop": [Interval(float, 0.0, 1.0)],
        "n_epochs": [Interval(int, 1, None)],
        "learning_rate": [Interval(float, 0.0, None, "neither")],
        "init_context_std": [Interval(float, 0.0, None)],
        "seed": [Interval(int, 0, None), InstanceOf((np.random.Generator,), allow_none=True)],
        "progress": [InstanceOf((bool,), allow_none=True)],
    }

    def __init__(
        self,
        n_context: int = 10,
        tau_context: float = 5.0,
        tau_output: float = 2.0,
        closed_loop: float = 1.0,
        n_epochs: int = 3000,
        learning_rate: float = 0.01,
        init_context_std: float = 1.0,
        seed: SeedLike = 0,
        progress: bool | None = None,
    ):
        self.n_context = n_context
        self.tau_context = tau_context
        self.tau_output = tau_output
        self.closed_loop = closed_loop
        self.n_epochs = n_epochs
        self.learning_rate = learning_rate
        self.init_context_std = init_context_std
        self.seed = seed
        self.progress = progress

    # -- helpers ------------------------------------------------------------------------------
    @property
    def _inv_tau(self) -> torch.Tensor:
        d, dev = self.n_io_, self.device
        tau = torch.cat(
            [
                torch.full((d,), float(self.tau_output), dtype=_DTYPE, device=dev),
                torch.full((self.n_context,), float(self.tau_context), dtype=_DTYPE, device=dev),
            ]
        )
        return 1.0 / tau

    _TENSORS = ("weights_", "bias_", "initial_context_", "first_samples_")

    @property
    def device(self) -> torch.device:
        """The device the weights are on (during ``fit``: the training device; else the CPU)."""
        w = getattr(self, "weights_", None)
        if isinstance(w, torch.Tensor):
            return w.device
        return getattr(self, "_fit_device", torch.device("cpu"))

    def to(self, device: Any) -> CTRNN:
        """Move the fitted network to ``device`` (``"cpu"``, ``"cuda"``, ``"auto"``); returns self.

        Raises:
            ConfigError: an unknown device, or ``cuda`` without a GPU.
        """
        dev = resolve_device(device, where="CTRNN.to")
        for name in self._TENSORS:
            t = getattr(self, name, None)
            if isinstance(t, torch.Tensor):
                setattr(self, name, t.to(dev))
        return self

    @staticmethod
    def _validate_sequences(sequences) -> list[np.ndarray]:
        if len(sequences) == 0:
            raise DatasetError("CTRNN.fit: field 'sequences' is empty; give at least one")
        out = []
        dim = None
        for k, seq in enumerate(sequences):
            a = np.asarray(seq, dtype=np.float64)
            if a.ndim != 2 or a.shape[0] < 2:
                raise DatasetError(
                    f"CTRNN.fit: sequence {k} has shape {a.shape}; expected (T >= 2, D)"
                )
            if dim is None:
                dim = a.shape[1]
            if a.shape[1] != dim:
                raise DatasetError(
                    f"CTRNN.fit: sequence {k} has {a.shape[1]} dimensions, sequence 0 has {dim}"
                )
            if not np.all(np.isfinite(a)) or a.min() < 0.0 or a.max() > 1.0:
                raise DatasetError(
                    f"CTRNN.fit: sequence {k} has values in [{a.min():.3g}, {a.max():.3g}]; "
                    "sigmoid outputs need every value finite and in [0, 1] (no (-1, -1) "
                    "'not seen' markers in training data)"
                )
            out.append(a)
        return out

    @staticmethod
    def sequences_hash(sequences) -> str:
        """Content hash (sha256, hex) of a list of sequences."""
        h = hashlib.sha256()
        for s in sequences:
            a = np.ascontiguousarray(np.asarray(s, dtype=np.float64))
            h.update(str(a.shape).encode())
            h.update(a.tobytes())
        return h.hexdigest()

    def _rollout(
        self,
        u0: torch.Tensor,
        n_steps: int,
        teacher: torch.Tensor | None = None,
        ratio: float = 1.0,
        weights: torch.Tensor | None = None,
        bias: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Run ``n_steps`` updates from potentials ``u0`` (B, N).

        Returns ``(outputs (B, n_steps + 1, D), final potentials (B, N))``; ``outputs[:, 0]`` is
        ``sigmoid(u0^o)``. Where ``teacher`` (B, >= n_steps, D) is given, the input at step t is
        ``ratio * y_t + (1 - ratio) * teacher[:, t]``.
        """
        w = self.weights_ if weights is None else weights
        b = self.bias_ if bias is None else bias
        inv_tau = self._inv_tau
        d = self.n_io_
        u = u0
        y = torch.sigmoid(u[:, :d])
        outs = [y]
        for t in range(n_steps):
            x = y if teacher is None or ratio >= 1.0 else ratio * y + (1 - ratio) * teacher[:, t]
            u = ctrnn_step(x, u, w, b, inv_tau)
            y = torch.sigmoid(u[:, :d])
            outs.append(y)
        return torch.stack(outs, dim=1), u

    def _initial_potentials(self, x0: torch.Tensor, c0: torch.Tensor) -> torch.Tensor:
        return torch.cat([_logit(x0), c0], dim=1)

    def sequence_loss(
        self,
        weights: torch.Tensor,
        bias: torch.Tensor,
        c0: torch.Tensor,
        data: torch.Tensor,
        mask: torch.Tensor,
    ) -> torch.Tensor:
        """Training loss: masked MSE of closed-/open-loop outputs against ``data``.

        Args:
            weights: (N, D + C) weights.
            bias: (N,) biases.
            c0: (S, C) initial context potentials.
            data: (S, T, D) sequences padded to a common length T.
            mask: (S, T) 1 where a sample exists (the first sample is never scored).

        Returns:
            The scalar mean over scored samples and dimensions of ``(y_t - s_t)^2``.
        """
        u0 = self._initial_potentials(data[:, 0], c0)
        out, _ = self._rollout(
            u0, data.shape[1] - 1, teacher=data, ratio=self.closed_loop, weights=weights, bias=bias
        )
        m = mask[:, 1:, None]
        err = (out[:, 1:] - data[:, 1:]) ** 2 * m
        return err.sum() / (m.sum() * data.shape[2])

    # -- estimator API --------------------------------------------------------------------------
    def fit(self, sequences, *, device: Any = None) -> CTRNN:
        """Learn weights and one initial context state per sequence by BPTT.

        Args:
            sequences: list of S arrays ``(T_k, D)`` with values in [0, 1], ``T_k >= 2``.
            device: where to train (``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device``;
                ``None``: :func:`~anticipation.device.default_device`). The network stays
                there; off the CPU the epoch losses are read once, after the last epoch.

        Returns:
            ``self``.

        Raises:
            ConfigError: a hyperparameter is out of range.
            DatasetError: empty list, inconsistent dimensions, values outside [0, 1].
        """
        self._validate_params()
        dev = resolve_device(device, where="CTRNN.fit")
        seqs = self._validate_sequences(sequences)
        rng = resolve_rng(self.seed)
        gen = torch.Generator().manual_seed(spawn_seed(rng))
        s_count, d, c = len(seqs), seqs[0].shape[1], self.n_context
        n = d + c
        t_max = max(len(s) for s in seqs)
        data = torch.zeros((s_count, t_max, d), dtype=_DTYPE)
        mask = torch.zeros((s_count, t_max), dtype=_DTYPE)
        for k, s in enumerate(seqs):
            data[k, : len(s)] = torch.from_numpy(s)
            mask[k, : len(s)] = 1.0
        data, mask = data.to(dev), mask.to(dev)
        self.n_io_ = d
        for name in self._TENSORS:  # a refit starts from nothing, on ``dev``
            self.__dict__.pop(name, None)
        self._fit_device = dev
        bound = 1.0 / np.sqrt(d + c)
        # drawn on the CPU and moved: the same initial state on every device
        weights = (
            ((torch.rand((n, d + c), generator=gen, dtype=_DTYPE) * 2 - 1) * bound).to(dev)
        ).requires_grad_()
        bias = (
            ((torch.rand((n,), generator=gen, dtype=_DTYPE) * 2 - 1) * bound).to(dev)
        ).requires_grad_()
        c0 = (
            (torch.randn((s_count, c), generator=gen, dtype=_DTYPE) * self.init_context_std).to(dev)
        ).requires_grad_()
        opt = torch.optim.Adam([weights, bias, c0], lr=self.learning_rate)
        losses = []
        bar = tqdm(
            range(self.n_epochs),
            desc="CTRNN BPTT",
            disable=None if self.progress is None else not self.progress,
            leave=False,
        )
        for _ in bar:
            opt.zero_grad()
            loss = self.sequence_loss(weights, bias, c0, data, mask)
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()) if dev.type == "cpu" else loss.detach())
        if dev.type != "cpu" and losses:
            losses = torch.stack(losses).cpu().tolist()
        self.weights_ = weights.detach().clone()
        self.bias_ = bias.detach().clone()
        self.initial_context_ = c0.detach().clone()
        self.first_samples_ = data[:, 0].clone()
        with torch.no_grad():
            self.final_loss_ = float(
                self.sequence_loss(self.weights_, self.bias_, self.initial_context_, data, mask)
            )
        self.loss_curve_ = np.asarray(losses)
        self.data_hash_ = self.sequences_hash(seqs)
        return self

    @property
    def n_sequences_(self) -> int:
        """Number of stored sequences S (= number of learned initial context states)."""
        self._check_is_fitted()
        return int(self.initial_context_.shape[0])

    def generate(
        self,
        contexts,
        n_steps: int,
        x0: np.ndarray | None = None,
    ) -> np.ndarray:
        """Closed-loop generation from initial context states.

        Args:
            contexts: (B,) indices of stored sequences, or (B, C) initial context potentials.
            n_steps: number of steps to generate.
            x0: (B, D) first inputs; default the stored first samples of the indexed sequences
                (required when ``contexts`` are potentials).

        Returns:
            (B, n_steps + 1, D) float64; index 0 is ``x0``, index t the prediction of ``s_t``.
        """
        self._check_is_fitted()
        arr = np.asarray(contexts)
        if arr.ndim == 1 and np.issubdtype(arr.dtype, np.integer):
            idx = torch.as_tensor(arr, dtype=torch.long).to(self.device)
            if idx.numel() and (idx.min() < 0 or idx.max() >= self.n_sequences_):
                raise DatasetError(
                    f"CTRNN.generate: context index out of range [0, {self.n_sequences_ - 1}]: "
                    f"{arr.tolist()}"
                )
            c0 = self.initial_context_[idx]
            first = self.first_samples_[idx]
        else:
            c0 = torch.as_tensor(np.atleast_2d(arr), dtype=_DTYPE).to(self.device)
            if x0 is None:
                raise DatasetError("CTRNN.generate: 'x0' is required with context potentials")
            first = None
        if x0 is not None:
            first = torch.as_tensor(np.atleast_2d(x0), dtype=_DTYPE).to(self.device)
        with torch.no_grad():
            out, _ = self._rollout(self._initial_potentials(first, c0), int(n_steps))
        return out.cpu().numpy()

    def recognize(
        self,
        observations: np.ndarray,
        mask: np.ndarray | None = None,
        n_iter: int = 60,
        learning_rate: float = 0.05,
    ) -> np.ndarray:
        """Fit the initial context potential of each observed window (weights frozen).

        Args:
            observations: (B, K, D) windows of the last K observations, values in [0, 1] where
                observed; ``observations[:, 0]`` must be observed (it is the start input).
            mask: (B, K) bool, True where observed (default all).
            n_iter: Adam iterations of the error regression, default 60.
            learning_rate: Adam step size, default 0.05.

        Returns:
            (B, C) fitted initial context potentials.
        """
        c0, _ = self._recognize(observations, mask, n_iter, learning_rate)
        return c0.cpu().numpy()

    def _recognize(self, observations, mask, n_iter, learning_rate):
        self._check_is_fitted()
        dev = self.device
        obs = torch.as_tensor(np.asarray(observations, dtype=np.float64)).to(dev)
        if obs.ndim != 3 or obs.shape[2] != self.n_io_ or obs.shape[1] < 1:
            raise DatasetError(
                f"CTRNN.recognize: 'observations' has shape {tuple(obs.shape)}; expected "
                f"(B, K >= 1, {self.n_io_})"
            )
        m = (
            torch.ones(obs.shape[:2], dtype=_DTYPE, device=dev)
            if mask is None
            else torch.as_tensor(np.asarray(mask), dtype=_DTYPE).to(dev)
        )
        b, k, _ = obs.shape
        obs = obs.clamp(0.0, 1.0)
        s = self.n_sequences_
        x0 = obs[:, 0]
        with torch.no_grad():  # best stored initial state per window
            u0 = self._initial_potentials(
                x0.repeat_interleave(s, 0), self.initial_context_.repeat(b, 1)
            )
            out, _ = self._rollout(
                u0, k - 1, teacher=obs.repeat_interleave(s, 0), ratio=self.closed_loop
            )
            err = (
                ((out - obs.repeat_interleave(s, 0)) ** 2).sum(-1) * m.repeat_interleave(s, 0)
            ).sum(-1)
            best = err.view(b, s).argmin(1)
        c0 = self.initial_context_[best].clone().requires_grad_()
        if k > 1 and n_iter > 0:
            opt = torch.optim.Adam([c0], lr=learning_rate)
            for _ in range(n_iter):
                opt.zero_grad()
                out, _ = self._rollout(
                    self._initial_potentials(x0, c0), k - 1, teacher=obs, ratio=self.closed_loop
                )
                loss = (((out - obs) ** 2).sum(-1) * m).sum()
                loss.backward()
                opt.step()
        return c0.detach(), obs

    def predict_ahead(
        self,
        observations: np.ndarray,
        n_ahead: int,
        mask: np.ndarray | None = None,
        n_iter: int = 60,
        learning_rate: float = 0.05,
    ) -> np.ndarray:
        """Recognise each window (:meth:`recognize`) and predict the next samples.

        Args:
            observations: (B, K, D) windows ending at the latest observation.
            n_ahead: P, the number of future samples to predict.
            mask: (B, K) bool, True where observed.
            n_iter: recognition iterations.
            learning_rate: recognition step size.

        Returns:
            (B, n_ahead, D): the predictions of the samples 1 .. P steps after the window.
        """
        c0, obs = self._recognize(observations, mask, n_iter, learning_rate)
        k = obs.shape[1]
        with torch.no_grad():
            u0 = self._initial_potentials(obs[:, 0], c0)
            _, u = self._rollout(u0, k - 1, teacher=obs, ratio=self.closed_loop)
            out, _ = self._rollout(u, int(n_ahead))
        return out[:, 1:].cpu().numpy()

    # -- persistence ----------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write the model directory (safetensors + manifest, :mod:`anticipation.models.io`)."""
        self._check_is_fitted()
        params = self.get_params()
        params["seed"] = self.seed if isinstance(self.seed, Integral) else None
        return save_model_dir(
            path,
            KIND,
            {
                "weights": self.weights_,
                "bias": self.bias_,
                "initial_context": self.initial_context_,
                "first_samples": self.first_samples_,
                "loss_curve": torch.as_tensor(self.loss_curve_),
            },
            params,
            seed=params["seed"],
            data_hash=self.data_hash_,
            extra={"n_io": self.n_io_, "final_loss": self.final_loss_},
        )

    @classmethod
    def load(cls, path: str | os.PathLike, device: Any = None) -> CTRNN:
        """Read a model directory written by :meth:`save` onto ``device``.

        ``device``: ``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device`` or ``None`` (the
        default device, :func:`~anticipation.device.default_device`).

        Raises:
            ModelFileError: wrong kind, missing tensors, shapes that disagree.
        """
        tensors, manifest = load_model_dir(path, KIND)
        hp = manifest.get("hyperparameters", {})
        try:
            net = cls(**hp)
            net._validate_params()
        except (TypeError, ConfigError) as exc:
            raise ModelFileError(
                f"{path}/manifest.json: field 'hyperparameters' invalid: {exc}"
            ) from exc
        for name in ("weights", "bias", "initial_context", "first_samples", "loss_curve"):
            if name not in tensors:
                raise ModelFileError(f"{path}: tensor {name!r} missing")
        n_io = int(manifest.get("extra", {}).get("n_io", -1))
        n = n_io + net.n_context
        if (
            tensors["weights"].shape != (n, n)
            or tensors["initial_context"].shape[1] != net.n_context
        ):
            raise ModelFileError(
                f"{path}: tensor 'weights' has shape {tuple(tensors['weights'].shape)}, expected "
                f"({n}, {n}) for n_io={n_io}, n_context={net.n_context}"
            )
        net.n_io_ = n_io
        net.weights_ = tensors["weights"].to(_DTYPE)
        net.bias_ = tensors["bias"].to(_DTYPE)
        net.initial_context_ = tensors["initial_context"].to(_DTYPE)
        net.first_samples_ = tensors["first_samples"].to(_DTYPE)
        net.loss_curve_ = tensors["loss_curve"].numpy()
        net.final_loss_ = float(manifest.get("extra", {}).get("final_loss", float("nan")))
        net.data_hash_ = manifest.get("data_hash")
        return net.to(resolve_device(device, where="CTRNN.load"))
