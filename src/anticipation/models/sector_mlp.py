"""P2's sector forward model: an MLP 12–15–10 trained with RPROP (P2 §2.4–2.5).

The network gets the 10 sector distances of one time step (px) and the motor command
``(v_L, v_R)`` (mm/s) and predicts the 10 sector distances 2 s later. Input and output units are
linear, the 15 hidden units sigmoidal; 12·15 + 15 + 15·10 + 10 = 355 parameters. Before training
the patterns are normalised to zero mean and unit variance per dimension (P2 §2.4); the
normalisation is part of the model, so :meth:`SectorForwardModel.predict` takes and returns
pixels and mm/s. Weights and biases start uniform in ``[−0.5, 0.5]`` (Hoffmann's thesis, ch. 7)
and are trained full-batch with resilient propagation for 3 000 epochs (P2 §2.5).

RPROP is the project's shared full-batch routine
(:func:`anticipation.models.training.train_full_batch`), by default the variant of the paper P2
cites (Riedmiller & Braun 1993, "rprop+", with weight backtracking) and optionally iRprop−
(what ``torch.optim.Rprop`` implements), with the published defaults η+ = 1.2, η− = 0.5,
Δ0 = 0.1, Δmin = 1e-6, Δmax = 50. Gradients come from autograd.

Example:
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> s = rng.uniform(40, 80, (200, 10)); c = rng.choice([-40.0, 0.0, 40.0], (200, 2))
    >>> m = SectorForwardModel(epochs=20).fit((s, c, s + 0.01 * c[:, :1]))
    >>> m.predict(s[:3], c[:3]).shape
    (3, 10)
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.special import expit

from anticipation._estimator import Estimator, InstanceOf, Interval, Options
from anticipation._seeding import torch_generator
from anticipation.device import resolve_device
from anticipation.errors import ConfigError, DatasetError, ModelFileError
from anticipation.models.io import load_model_dir, save_model_dir
from anticipation.models.training import RPROP_VARIANTS, train_full_batch

N_SECTORS = 10
"""Sector values per observation (P2 §2.4: 10 sectors of 36°)."""
N_MOTORS = 2
"""Motor command entries: left and right wheel speed in mm/s."""
KIND = "sector_mlp"
"""Model kind written into ``manifest.json``."""

_DTYPE = torch.float64


def _as_patterns(data: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Return ``(sensors (N, 10), commands (N, 2), targets (N, 10), content hash)``.

    ``data`` is a dataset with ``frames`` (F, 10), ``src``, ``dst`` (N,) and ``commands``
    (N, 2) (``anticipation.explore.dataset.Dataset``), or a tuple of the three arrays.
    """
    if isinstance(data, tuple | list):
        if len(data) != 3:
            raise DatasetError(
                f"fit data must be a Dataset or a tuple (sensors, commands, targets); got a "
                f"sequence of length {len(data)}"
            )
        sensors, commands, targets = (np.asarray(a, dtype=np.float64) for a in data)
        origin = "fit data"
    else:
        for attr in ("frames", "src", "dst", "commands"):
            if not hasattr(data, attr):
                raise DatasetError(
                    f"fit data has no field {attr!r}; pass a sector Dataset (frames (F, 10)) or a "
                    "tuple (sensors, commands, targets)"
                )
        frames = np.asarray(data.frames, dtype=np.float64)
        if frames.ndim != 2 or frames.shape[1] != N_SECTORS:
            raise DatasetError(
                f"dataset field 'frames' has shape {frames.shape}; a sector dataset has "
                f"(F, {N_SECTORS})"
            )
        src = np.asarray(data.src, dtype=np.int64)
        dst = np.asarray(data.dst, dtype=np.int64)
        sensors, targets = frames[src], frames[dst]
        commands = np.asarray(data.commands, dtype=np.float64)
        origin = "dataset"
    n = sensors.shape[0] if sensors.ndim == 2 else -1
    for name, arr, width in (
        ("sensors", sensors, N_SECTORS),
        ("commands", commands, N_MOTORS),
        ("targets", targets, N_SECTORS),
    ):
        if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] != n:
            raise DatasetError(
                f"{origin}: field {name!r} has shape {arr.shape}; expected (N, {width}) with the "
                f"same N for sensors, commands and targets"
            )
        if not np.all(np.isfinite(arr)):
            raise DatasetError(f"{origin}: field {name!r} contains NaN or infinite values")
    if n < 2:
        raise DatasetError(f"{origin}: need at least 2 patterns to normalise; got {n}")
    digest = hashlib.sha256()
    for arr in (sensors, commands, targets):
        digest.update(np.ascontiguousarray(arr).tobytes())
    return sensors, commands, targets, digest.hexdigest()[:16]


def _to_tensor(x: Any, name: str, width: int) -> tuple[torch.Tensor, bool]:
    """Convert ``x`` ([B, width] or [width]) to a float64 tensor [B, width]; flag if unbatched."""
    t = x if isinstance(x, torch.Tensor) else torch.as_tensor(np.asarray(x, dtype=np.float64))
    t = t.to(_DTYPE)
    single = t.ndim == 1
    if single:
        t = t.unsqueeze(0)
    if t.ndim != 2 or t.shape[1] != width:
        raise ConfigError(
            f"{name} must have shape (B, {width}) or ({width},); got {tuple(x.shape)}"
        )
    return t, single


def _to_array(x: Any, name: str, width: int) -> tuple[np.ndarray, bool]:
    """Like :func:`_to_tensor` for NumPy: float64 array [B, width]; flag if unbatched."""
    a = np.asarray(x, dtype=np.float64)
    single = a.ndim == 1
    if single:
        a = a[None]
    if a.ndim != 2 or a.shape[1] != width:
        raise ConfigError(f"{name} must have shape (B, {width}) or ({width},); got {np.shape(x)}")
    return a, single


class SectorForwardModel(Estimator):
    """MLP forward model on P2's 10-sector representation (P2 §2.5).

    Args:
        n_hidden: hidden sigmoid units (P2: 15).
        epochs: full-batch RPROP epochs (P2: 3 000).
        init_range: weights and biases start uniform in ``[−init_range, init_range]``
            (thesis: 0.5).
        step_init: RPROP's initial step Δ0 (``lr`` of :class:`torch.optim.Rprop`; default 0.1).
        step_min: smallest RPROP step Δmin (default 1e-6).
        step_max: largest RPROP step Δmax (default 50).
        eta_minus: step factor on a gradient sign change η− (default 0.5).
        eta_plus: step factor on an unchanged sign η+ (default 1.2).
        rprop_variant: ``"rprop+"`` (default: Riedmiller & Braun's algorithm with weight
            backtracking, which P2 cites) or ``"irprop-"`` (what ``torch.optim.Rprop`` does).
        seed: int or NumPy generator for the weight initialisation (same seed, same model).
        progress: show a tqdm bar over epochs (``None``: only on a terminal).

    Attributes:
        w1_: hidden weights, float64 tensor (n_hidden, 12), on normalised inputs.
        b1_: hidden biases (n_hidden,).
        w2_: output weights (10, n_hidden), producing normalised outputs.
        b2_: output biases (10,).
        in_mean_, in_std_: input normalisation (12,): 10 sectors (px) then v_L, v_R (mm/s).
        out_mean_, out_std_: output normalisation (10,) in px.
        sensor_min_, sensor_max_: per-sector range of the training sensor values (10,) in px;
            planners use it to keep predictions inside what the model has seen.
        loss_curve_: training loss per epoch, before that epoch's update (mean over patterns of
            the summed squared error of the normalised outputs), float64 array (epochs,).
        n_patterns_: number of training patterns.
        data_hash_: content hash of the training patterns.
    """

    _parameter_constraints = {
        "n_hidden": [Interval(int, 1, None)],
        "epochs": [Interval(int, 1, None)],
        "init_range": [Interval(float, 0.0, None, closed="neither")],
        "step_init": [Interval(float, 0.0, None, closed="neither")],
        "step_min": [Interval(float, 0.0, None, closed="neither")],
        "step_max": [Interval(float, 0.0, None, closed="neither")],
        "eta_minus": [Interval(float, 0.0, 1.0, closed="neither")],
        "eta_plus": [Interval(float, 1.0, None, closed="neither")],
        "rprop_variant": [Options(RPROP_VARIANTS)],
        "seed": [Interval(int, 0, None), InstanceOf((np.random.Generator,), allow_none=True)],
        "progress": [Options((True, False, None))],
    }

    def __init__(
        self,
        *,
        n_hidden: int = 15,
        epochs: int = 3000,
        init_range: float = 0.5,
        step_init: float = 0.1,
        step_min: float = 1e-6,
        step_max: float = 50.0,
        eta_minus: float = 0.5,
        eta_plus: float = 1.2,
        rprop_variant: str = "rprop+",
        seed: int | np.random.Generator | None = 0,
        progress: bool | None = False,
    ) -> None:
        self.n_hidden = n_hidden
        self.epochs = epochs
        self.init_range = init_range
        self.step_init = step_init
        self.step_min = step_min
        self.step_max = step_max
        self.eta_minus = eta_minus
        self.eta_plus = eta_plus
        self.rprop_variant = rprop_variant
        self.seed = seed
        self.progress = progress

    # ------------------------------------------------------------------ fitting
    def fit(self, data: Any, *, device: Any = None) -> SectorForwardModel:
        """Train on the patterns ``(x_t, m_t) -> x_{t+1}`` of ``data``.

        Args:
            data: a sector dataset (``frames`` (F, 10) px, ``src``/``dst`` (N,), ``commands``
                (N, 2) mm/s), or a tuple ``(sensors (N, 10), commands (N, 2), targets (N, 10))``.
            device: where to train (``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device``;
                ``None``: :func:`~anticipation.device.default_device`). The network has 355
                weights: a GPU gains nothing here, but the option keeps every model alike.

        Returns:
            ``self``, fitted.

        Raises:
            ConfigError: a hyperparameter outside its range.
            DatasetError: wrong shapes, fewer than two patterns, or non-finite values.
        """
        self._validate_params()
        if self.step_min > self.step_init or self.step_init > self.step_max:
            raise ConfigError(
                "SectorForwardModel needs step_min <= step_init <= step_max; got "
                f"{self.step_min}, {self.step_init}, {self.step_max}"
            )
        dev = resolve_device(device, where="SectorForwardModel.fit")
        sensors, commands, targets, data_hash = _as_patterns(data)
        inputs = np.concatenate([sensors, commands], axis=1)
        in_mean, in_std = inputs.mean(0), inputs.std(0)
        out_mean, out_std = targets.mean(0), targets.std(0)
        in_std[in_std == 0] = 1.0
        out_std[out_std == 0] = 1.0
        x = torch.as_tensor((inputs - in_mean) / in_std, dtype=_DTYPE).to(dev)
        y = torch.as_tensor((targets - out_mean) / out_std, dtype=_DTYPE).to(dev)

        gen = torch_generator(self.seed)
        r = float(self.init_range)
        n_in, n_h, n_out = N_SECTORS + N_MOTORS, self.n_hidden, N_SECTORS
        params = [  # drawn on the CPU: the same initial weights on every device
            (torch.rand(shape, generator=gen, dtype=_DTYPE) * 2 * r - r).to(dev)
            for shape in ((n_h, n_in), (n_h,), (n_out, n_h), (n_out,))
        ]

        def loss_and_grad() -> tuple[float, list[torch.Tensor]]:
            w1, b1, w2, b2 = (p.detach().requires_grad_() for p in params)
            pred = torch.sigmoid(x @ w1.T + b1) @ w2.T + b2
            loss = ((pred - y) ** 2).sum(1).mean()
            grads = torch.autograd.grad(loss, (w1, b1, w2, b2))
            return loss.item(), list(grads)

        history = train_full_batch(
            params,
            loss_and_grad,
            epochs=self.epochs,
            rprop={
                "variant": self.rprop_variant,
                "eta_plus": self.eta_plus,
                "eta_minus": self.eta_minus,
                "delta0": self.step_init,
                "delta_max": self.step_max,
                "delta_min": self.step_min,
            },
            progress=self.progress,
            desc="RPROP sector model",
        )
        losses = np.asarray(history.train_loss, dtype=np.float64)

        self.w1_, self.b1_, self.w2_, self.b2_ = (p.detach().clone() for p in params)
        self.in_mean_ = torch.as_tensor(in_mean, dtype=_DTYPE).to(dev)
        self.in_std_ = torch.as_tensor(in_std, dtype=_DTYPE).to(dev)
        self.out_mean_ = torch.as_tensor(out_mean, dtype=_DTYPE).to(dev)
        self.out_std_ = torch.as_tensor(out_std, dtype=_DTYPE).to(dev)
        self.sensor_min_ = sensors.min(0)
        self.sensor_max_ = sensors.max(0)
        self.loss_curve_ = losses
        self.n_patterns_ = int(sensors.shape[0])
        self.data_hash_ = data_hash
        self._np = None
        return self

    # ------------------------------------------------------------------ devices
    _WEIGHTS = ("w1_", "b1_", "w2_", "b2_", "in_mean_", "in_std_", "out_mean_", "out_std_")

    @property
    def device(self) -> torch.device:
        """The device the weights are on (the CPU before ``fit``)."""
        w = getattr(self, "w1_", None)
        return w.device if isinstance(w, torch.Tensor) else torch.device("cpu")

    def to(self, device: Any) -> SectorForwardModel:
        """Move the fitted model to ``device`` (``"cpu"``, ``"cuda"``, ``"auto"``); returns self.

        Raises:
            ConfigError: an unknown device, or ``cuda`` without a GPU.
        """
        dev = resolve_device(device, where="SectorForwardModel.to")
        for name in self._WEIGHTS:
            t = getattr(self, name, None)
            if isinstance(t, torch.Tensor):
                setattr(self, name, t.to(dev))
        return self

    # ------------------------------------------------------------------ prediction
    @property
    def n_parameters(self) -> int:
        """Number of trainable weights and biases (355 for P2's 12–15–10 network)."""
        return (N_SECTORS + N_MOTORS + 1) * self.n_hidden + (self.n_hidden + 1) * N_SECTORS

    def forward(self, sensors: torch.Tensor, commands: torch.Tensor) -> torch.Tensor:
        """The network on tensors, differentiable, without input checks.

        Args:
            sensors: float64 tensor [B, 10], px.
            commands: float64 tensor [B, 2], mm/s.

        Returns:
            Predicted sensors [B, 10], px.
        """
        z = (torch.cat([sensors, commands], dim=-1) - self.in_mean_) / self.in_std_
        out = torch.sigmoid(z @ self.w1_.T + self.b1_) @ self.w2_.T + self.b2_
        return out * self.out_std_ + self.out_mean_

    def predict(self, sensors: Any, commands: Any) -> Any:
        """Predict the sector values 2 s after executing ``commands`` from ``sensors``.

        Torch tensors are computed with torch (float64) on the model's device and returned on
        the input's device; anything else with NumPy (faster for the small batches of the
        sequential planners); the result has the input's type.

        Args:
            sensors: [B, 10] or [10], px (torch tensor or array-like).
            commands: [B, 2] or [2], ``(v_L, v_R)`` in mm/s.

        Returns:
            [B, 10] (or [10]) px; a float64 torch tensor if ``sensors`` was a tensor, else a
            NumPy array.
        """
        if getattr(self, "_np", None) is None:
            self._check_is_fitted()
            self._np = tuple(
                t.cpu().numpy()
                for t in (
                    self.in_mean_,
                    self.in_std_,
                    self.w1_,
                    self.b1_,
                    self.w2_,
                    self.b2_,
                    self.out_mean_,
                    self.out_std_,
                )
            )
        if isinstance(sensors, torch.Tensor):
            s, single = _to_tensor(sensors, "sensors", N_SECTORS)
            c, _ = _to_tensor(commands, "commands", N_MOTORS)
        else:
            s, single = _to_array(sensors, "sensors", N_SECTORS)
            c, _ = _to_array(commands, "commands", N_MOTORS)
        if c.shape[0] != s.shape[0]:
            raise ConfigError(
                f"sensors and commands must have the same batch size; got {s.shape[0]} and "
                f"{c.shape[0]}"
            )
        if isinstance(s, torch.Tensor):
            dev = self.device
            with torch.no_grad():
                out = self.forward(s.to(dev), c.to(dev)).to(s.device)
        else:
            in_mean, in_std, w1, b1, w2, b2, out_mean, out_std = self._np
            z = (np.concatenate([s, c], axis=-1) - in_mean) / in_std
            h = expit(z @ w1.T + b1)
            out = (h @ w2.T + b2) * out_std + out_mean
        return out[0] if single else out

    def normalise_inputs(self, sensors: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """Map raw inputs ([N, 10] px, [N, 2] mm/s) to the network's normalised inputs [N, 12]."""
        self._check_is_fitted()
        x = np.concatenate([np.asarray(sensors), np.asarray(commands)], axis=-1)
        return (x - self.in_mean_.cpu().numpy()) / self.in_std_.cpu().numpy()

    def denormalise_inputs(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Undo :meth:`normalise_inputs`: ``[N, 12] -> (sensors [N, 10], commands [N, 2])``."""
        self._check_is_fitted()
        x = np.asarray(z) * self.in_std_.cpu().numpy() + self.in_mean_.cpu().numpy()
        return x[..., :N_SECTORS], x[..., N_SECTORS:]

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """Write the model directory (``weights.safetensors`` + ``manifest.json``) atomically."""
        self._check_is_fitted()
        params = self.get_params()
        seed = params.pop("seed")
        params["seed"] = seed if isinstance(seed, int) else None
        tensors = {
            "w1": self.w1_,
            "b1": self.b1_,
            "w2": self.w2_,
            "b2": self.b2_,
            "in_mean": self.in_mean_,
            "in_std": self.in_std_,
            "out_mean": self.out_mean_,
            "out_std": self.out_std_,
            "sensor_min": torch.as_tensor(self.sensor_min_),
            "sensor_max": torch.as_tensor(self.sensor_max_),
            "loss_curve": torch.as_tensor(self.loss_curve_),
        }
        return save_model_dir(
            path,
            KIND,
            tensors,
            params,
            seed=params["seed"],
            data_hash=self.data_hash_,
            extra={
                "n_patterns": self.n_patterns_,
                "n_parameters": self.n_parameters,
                "final_loss": float(self.loss_curve_[-1]),
                "optimizer": f"full-batch RPROP ({self.rprop_variant}), "
                "anticipation.models.training",
                "architecture": f"{N_SECTORS + N_MOTORS}-{self.n_hidden}-{N_SECTORS}, "
                "identity input/output, sigmoid hidden",
            },
        )

    @classmethod
    def load(cls, path: str | os.PathLike, device: Any = None) -> SectorForwardModel:
        """Read a model directory written by :meth:`save` onto ``device``.

        ``device``: ``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device`` or ``None`` (the
        default device, :func:`~anticipation.device.default_device`).

        Raises:
            ModelFileError: not a sector model, or tensors inconsistent with the manifest.
        """
        tensors, manifest = load_model_dir(path, KIND)
        hp = dict(manifest.get("hyperparameters", {}))
        try:
            model = cls(**hp)
            model._validate_params()
        except (TypeError, ConfigError) as exc:
            raise ModelFileError(
                f"{Path(path) / 'manifest.json'}: field 'hyperparameters' does not match "
                f"{cls.__name__} ({exc})"
            ) from exc
        n_h = model.n_hidden
        expected = {
            "w1": (n_h, N_SECTORS + N_MOTORS),
            "b1": (n_h,),
            "w2": (N_SECTORS, n_h),
            "b2": (N_SECTORS,),
            "in_mean": (N_SECTORS + N_MOTORS,),
            "in_std": (N_SECTORS + N_MOTORS,),
            "out_mean": (N_SECTORS,),
            "out_std": (N_SECTORS,),
            "sensor_min": (N_SECTORS,),
            "sensor_max": (N_SECTORS,),
        }
        for name, shape in expected.items():
            if name not in tensors or tuple(tensors[name].shape) != shape:
                got = tuple(tensors[name].shape) if name in tensors else "missing"
                raise ModelFileError(
                    f"{Path(path)}: tensor {name!r} is {got}; a sector model with n_hidden={n_h} "
                    f"needs {shape}"
                )
        model.w1_ = tensors["w1"].to(_DTYPE)
        model.b1_ = tensors["b1"].to(_DTYPE)
        model.w2_ = tensors["w2"].to(_DTYPE)
        model.b2_ = tensors["b2"].to(_DTYPE)
        model.in_mean_ = tensors["in_mean"].to(_DTYPE)
        model.in_std_ = tensors["in_std"].to(_DTYPE)
        model.out_mean_ = tensors["out_mean"].to(_DTYPE)
        model.out_std_ = tensors["out_std"].to(_DTYPE)
        model.sensor_min_ = tensors["sensor_min"].numpy().astype(np.float64)
        model.sensor_max_ = tensors["sensor_max"].numpy().astype(np.float64)
        model.loss_curve_ = tensors["loss_curve"].numpy().astype(np.float64)
        model.n_patterns_ = int(manifest.get("extra", {}).get("n_patterns", 0))
        model.data_hash_ = manifest.get("data_hash")
        model._np = None
        return model.to(resolve_device(device, where="SectorForwardModel.load"))
