"""P1's forward model: one three-layer perceptron per retina pixel (P1 §3.3, Eq. 1, Fig. 5).

Pixel p of the next image is predicted from the 11 × 11 neighbourhood of p in the current image
(zeros outside the image) and the two wheel speeds::

    f_p(x) = α_p + Σ_i β_pi · σ(Σ_j φ_pij x_j + b_pi),      σ(z) = 1 / (1 + e^(−z))

with n_I = 123 inputs (121 pixels in row-major order of the offsets (−5..5) × (−5..5), then
v_L / s and v_R / s), n_H = 15 sigmoid hidden units and one linear output. The paper writes the
hidden bias as −θ; here ``b = −θ``. Every weight and bias is initialised uniformly in
[−0.1, 0.1] (P1 §3.3).

**Speed scaling.** Wheel speeds arrive in mm/s and are divided by ``speed_scale`` (default
60 mm/s, the largest speed of P1's exploration set), so that they lie in [−1, 1] like the pixels.

**Skipped pixels.** Pixels whose training target never changes beyond sensor noise (standard
deviation below ``skip_tol`` = 0.01 over all training targets: outside the mirror's disk, under
the robot's cover; the simulated camera's noise alone gives them a standard deviation of about
0.002) get no perceptron; they always predict their training mean. ``active_`` marks the pixels
that do have one.

**Implementation.** The 1 600 (or fewer, see above) perceptrons form one locally connected layer.
Each image of a batch becomes one column of a matrix ``A`` with 1 600 pixel rows, one zero row
(the "outside the image" input) and two motor rows; one precomputed index gathers every pixel's
123 inputs with ``index_select`` straight into the ``[pixels, 123, batch]`` layout of a batched
matrix multiply, in chunks of ``chunk_pixels`` pixels so the gathered block stays in cache. Small
batches (at most :data:`ROW_BATCH` images on the CPU: one image, a few candidate plans of the act
loop) take the transposed layout instead, ``[pixels, batch, 123] @ [pixels, 123, 15]``: every
pixel's weights are read once for the whole batch, which is 2.1-3.2 x faster at 2-4 images
(see :data:`ROW_BATCH`; ``benchmarks/bench_drive.py`` times the step). Both give the per-pixel
MLP of Eq. 1 (a test compares them with a loop over the pixels).
Training uses hand-written gradients over tiles of pixels × patterns and full-batch RPROP
(:mod:`anticipation.models.training`). During training the weights live in a *packed* layout
(:meth:`PixelForwardModel._pack`): per pixel a (16, 128) matrix holding φ (15 × 123), the hidden
biases as a 124th input column fed by a row of ones, and zeros (one padding hidden unit with
β = 0, four padding inputs fed by the zero row). Small-matrix GEMM kernels run 10–25 % faster on
16 × 128 blocks than on 15 × 123 ones, and the hidden-bias gradient falls out of the weight
GEMM. The padding never changes a result: padding inputs are always zero and the padding
unit's output weight is held at zero, so their gradients vanish and RPROP never moves them.

**Devices** (issue 17). ``fit(..., device=...)``, ``load(path, device=...)`` and :meth:`to` put
the weights on a torch device (default :func:`anticipation.device.default_device`: the CPU
unless ``--device`` or ``$ANTICIPATION_DEVICE`` says otherwise); every buffer is then created
there and a training epoch makes no host round trip (the loss is summed on the device). On the
CPU the chunked gathers above are kept as they are (same numbers as before devices existed); on
a GPU one chunk holds every pixel, the shape a GPU runs best. ``predict`` returns its images on
the device of the images it was given (NumPy: the CPU), so callers written for the CPU work
unchanged. Model files are device-free: the same bytes whichever device trained the model.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from anticipation._estimator import Estimator, InstanceOf, Interval, Options
from anticipation._seeding import resolve_rng, spawn_seed
from anticipation.device import resolve_device
from anticipation.errors import ConfigError, DatasetError, ModelFileError
from anticipation.models import cpu_kernels
from anticipation.models.io import load_model_dir, save_model_dir
from anticipation.models.training import RPROP_VARIANTS, TrainingHistory, train_full_batch

SIZE = 40
N_PIXELS = SIZE * SIZE
KIND = "pixel_mlp"
ROW_BATCH = 8
"""Largest CPU batch that takes the row layout (module docstring): up to 8 images it beats the
chunked column layout, from about 12 on the column layout is as fast or faster (measured with
P1's trained quick model, one thread, the forward model alone: 1.3 against 4.1 ms at 2 images,
1.8 against 4.4 ms at 3, 3.5 against 5.2 ms at 8)."""


def neighbourhood_index(radius: int = 5, size: int = SIZE) -> np.ndarray:
    """Column indices of every pixel's inputs in the matrix ``[pixels; 0; v_L; v_R]``.

    Args:
        radius: half-width of the square neighbourhood (P1: 5, an 11 × 11 region).
        size: image side in pixels.

    Returns:
        int64 array (size², (2·radius + 1)² + 2): row p lists, in row-major offset order, the
        flat index of each neighbour of pixel p, or ``size²`` (the zero row) where the neighbour
        lies outside the image, followed by ``size² + 1`` and ``size² + 2`` (the two motor rows).
    """
    offsets = np.arange(-radius, radius + 1)
    rows = np.arange(size)[:, None, None, None] + offsets[None, None, :, None]
    cols = np.arange(size)[None, :, None, None] + offsets[None, None, None, :]
    rows, cols = np.broadcast_arrays(rows, cols)
    inside = (rows >= 0) & (rows < size) & (cols >= 0) & (cols < size)
    flat = np.where(inside, rows * size + cols, size * size)
    flat = flat.reshape(size * size, -1)
    motors = np.broadcast_to(np.array([size * size + 1, size * size + 2]), (size * size, 2))
    return np.concatenate([flat, motors], axis=1).astype(np.int64)


def dataset_hash(frames: np.ndarray, src: np.ndarray, dst: np.ndarray, cmd: np.ndarray) -> str:
    """A content hash (SHA-256, hex) of the arrays that define a set of training patterns."""
    h = hashlib.sha256()
    for a in (frames, src, dst, cmd):
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def held_out_split(
    sequence: np.ndarray, fraction: float, rng: np.random.Generator, owner: str
) -> tuple[np.ndarray, np.ndarray]:
    """Pattern indices ``(train, held_out)``: ``fraction`` of the sequences drawn by ``rng``.

    Whole sequences are held out (their patterns share frames). ``owner`` names the estimator
    in the error.

    Raises:
        DatasetError: the fraction leaves no training or no held-out sequence.
    """
    uniq = np.unique(sequence)
    n_held = int(round(fraction * uniq.size))
    if n_held < 1 or n_held >= uniq.size:
        raise DatasetError(
            f"{owner}.fit: held_out={fraction} of {uniq.size} sequences leaves no training or "
            "no held-out sequence; change 'held_out'"
        )
    mask = np.isin(sequence, rng.permutation(uniq)[:n_held])
    return np.flatnonzero(~mask), np.flatnonzero(mask)


def _as_tensor(
    x: Any, name: str, shape_tail: tuple[int, ...], device: torch.device | None = None
) -> torch.Tensor:
    t = torch.as_tensor(x)
    if t.dtype != torch.float32 or (device is not None and t.device != device):
        t = t.to(device=device, dtype=torch.float32)
    if t.ndim == len(shape_tail):
        t = t.unsqueeze(0)
    if t.ndim != len(shape_tail) + 1 or tuple(t.shape[1:]) != shape_tail:
        raise ConfigError(
            f"PixelForwardModel: {name} must have shape [B, {', '.join(map(str, shape_tail))}]; "
            f"got {tuple(torch.as_tensor(x).shape)}"
        )
    return t


def _pattern_arrays(dataset: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pull ``frames, src, dst, commands`` out of a Dataset (docs/INTERFACES.md) and check them."""
    try:
        frames = np.asarray(dataset.frames, dtype=np.float32)
        src = np.asarray(dataset.src, dtype=np.int64)
        dst = np.asarray(dataset.dst, dtype=np.int64)
        cmd = np.asarray(dataset.commands, dtype=np.float32)
    except AttributeError as exc:
        raise DatasetError(
            f"PixelForwardModel.fit: expected a Dataset with frames, src, dst, commands ({exc})"
        ) from exc
    if frames.ndim != 3 or frames.shape[1:] != (SIZE, SIZE):
        raise DatasetError(
            f"PixelForwardModel.fit: field 'frames' must have shape (F, 40, 40); got {frames.shape}"
        )
    n = src.shape[0]
    if src.shape != (n,) or dst.shape != (n,) or cmd.shape != (n, 2) or n == 0:
        raise DatasetError(
            f"PixelForwardModel.fit: fields 'src', 'dst' (N,) and 'commands' (N, 2) disagree or "
            f"are empty: {src.shape}, {dst.shape}, {cmd.shape}"
        )
    f = frames.shape[0]
    for name, a in (("src", src), ("dst", dst)):
        if a.min() < 0 or a.max() >= f:
            raise DatasetError(
                f"PixelForwardModel.fit: field {name!r} holds frame indices in "
                f"[{a.min()}, {a.max()}]; allowed [0, {f - 1}]"
            )
    return frames, src, dst, cmd


class PixelForwardModel(Estimator):
    """1 600 per-pixel MLPs predicting the next 40 × 40 retina image (P1 §3.3).

    Args:
        n_hidden: hidden sigmoid units per pixel (P1: 15).
        radius: neighbourhood half-width (P1: 5, i.e. 11 × 11 inputs).
        speed_scale: wheel speeds (mm/s) are divided by this before entering the network.
        init_range: weights and biases start uniform in [−init_range, init_range] (P1: 0.1).
        epochs: full-batch RPROP epochs (P1: 2 000).
        variant: ``"rprop+"`` (Riedmiller & Braun 1993, the default) or ``"irprop-"``
            (``torch.optim.Rprop``); see :mod:`anticipation.models.training`.
        eta_plus, eta_minus, delta0, delta_max, delta_min: RPROP parameters (defaults 1.2, 0.5,
            0.1, 50, 1e-6).
        held_out: fraction of the exploration *sequences* kept out of training to measure a
            held-out loss; 0 trains on everything (the paper's recipe).
        patience: with ``held_out`` > 0, stop when the held-out loss has not improved for this
            many epochs (``None``: run all epochs); the best held-out weights are kept either way.
        eval_every: epochs between held-out evaluations.
        skip_tol: pixels whose training target has a standard deviation below this are skipped.
        chunk_pixels: pixels per batched-matmul chunk (speed only; results do not depend on it).
        tile_patterns: patterns per training tile (speed only).
        seed: an int, a NumPy generator or ``None``; drives the initial weights and the held-out
            split.
        progress: show progress bars (``None``: only on a terminal).

    Attributes:
        active_: bool (40, 40), the pixels that have a perceptron.
        constant_: float32 (40, 40), the prediction of skipped pixels (their training mean).
        weights_in_: float32 (P, n_hidden, 123), φ of the P active pixels (row-major order).
        bias_in_: float32 (P, n_hidden), b = −θ.
        weights_out_: float32 (P, n_hidden), β.
        bias_out_: float32 (P,), α.
        history_: :class:`~anticipation.models.training.TrainingHistory` of the fit.
        data_hash_: content hash of the training patterns.
    """

    _parameter_constraints: ClassVar[dict[str, list]] = {
        "n_hidden": [Interval(int, 1, None)],
        "radius": [Interval(int, 0, 19)],
        "speed_scale": [Interval(float, 0, None, closed="neither")],
        "init_range": [Interval(float, 0, None, closed="neither")],
        "epochs": [Interval(int, 0, None)],
        "variant": [Options(RPROP_VARIANTS)],
        "eta_plus": [Interval(float, 1, None, closed="neither")],
        "eta_minus": [Interval(float, 0, 1, closed="neither")],
        "delta0": [Interval(float, 0, None, closed="neither")],
        "delta_max": [Interval(float, 0, None, closed="neither")],
        "delta_min": [Interval(float, 0, None, closed="neither")],
        "held_out": [Interval(float, 0, 1, closed="left")],
        "patience": [Interval(int, 1, None), InstanceOf((type(None),), allow_none=True)],
        "eval_every": [Interval(int, 1, None)],
        "skip_tol": [Interval(float, 0, None)],
        "chunk_pixels": [Interval(int, 1, N_PIXELS)],
        "tile_patterns": [Interval(int, 1, None)],
        "seed": [Interval(int, 0, None), InstanceOf((np.random.Generator,), allow_none=True)],
        "progress": [InstanceOf((bool,), allow_none=True)],
    }

    def __init__(
        self,
        *,
        n_hidden: int = 15,
        radius: int = 5,
        speed_scale: float = 60.0,
        init_range: float = 0.1,
        epochs: int = 2000,
        variant: str = "rprop+",
        eta_plus: float = 1.2,
        eta_minus: float = 0.5,
        delta0: float = 0.1,
        delta_max: float = 50.0,
        delta_min: float = 1e-6,
        held_out: float = 0.0,
        patience: int | None = None,
        eval_every: int = 10,
        skip_tol: float = 0.01,
        chunk_pixels: int = 32,
        tile_patterns: int = 512,
        seed: int | np.random.Generator | None = 0,
        progress: bool | None = None,
    ) -> None:
        self.n_hidden = n_hidden
        self.radius = radius
        self.speed_scale = speed_scale
        self.init_range = init_range
        self.epochs = epochs
        self.variant = variant
        self.eta_plus = eta_plus
        self.eta_minus = eta_minus
        self.delta0 = delta0
        self.delta_max = delta_max
        self.delta_min = delta_min
        self.held_out = held_out
        self.patience = patience
        self.eval_every = eval_every
        self.skip_tol = skip_tol
        self.chunk_pixels = chunk_pixels
        self.tile_patterns = tile_patterns
        self.seed = seed
        self.progress = progress

    # ------------------------------------------------------------------ structure
    @property
    def n_inputs(self) -> int:
        """Inputs per perceptron: (2·radius + 1)² pixels + 2 wheel speeds (P1: 123)."""
        return (2 * self.radius + 1) ** 2 + 2

    def _set_structure(self, active: np.ndarray, device: torch.device | None = None) -> None:
        dev = torch.device("cpu") if device is None else device
        self.active_ = np.asarray(active, dtype=bool).reshape(SIZE, SIZE)
        pixels = np.flatnonzero(self.active_.ravel())
        self._pixels = torch.from_numpy(pixels).to(dev)
        idx = neighbourhood_index(self.radius)[pixels]
        self._index = torch.from_numpy(np.ascontiguousarray(idx.ravel())).to(dev)
        self._packed_idx = None

    @property
    def device(self) -> torch.device:
        """The device the weights are on (the CPU before ``fit``)."""
        w = getattr(self, "weights_in_", None)
        return w.device if isinstance(w, torch.Tensor) else torch.device("cpu")

    def to(self, device: Any) -> PixelForwardModel:
        """Move the fitted model to ``device`` (``"cpu"``, ``"cuda"``, ``"auto"``); returns self.

        Raises:
            ConfigError: an unknown device, or ``cuda`` without a GPU.
        """
        dev = resolve_device(device, where="PixelForwardModel.to")
        if not hasattr(self, "weights_in_"):
            return self
        for name in ("weights_in_", "bias_in_", "weights_out_", "bias_out_", "_constant_flat"):
            setattr(self, name, getattr(self, name).to(dev))
        self._pixels = self._pixels.to(dev)
        self._index = self._index.to(dev)
        self._packed_idx = None
        self.__dict__.pop("_derived_cache", None)
        return self

    def _hyper(self) -> dict[str, Any]:
        params = self.get_params()
        if isinstance(params["seed"], np.random.Generator):
            params["seed"] = None
        return params

    # ------------------------------------------------------------------ inference
    def _input_matrix(self, images: torch.Tensor, commands: torch.Tensor) -> torch.Tensor:
        """Return A = [pixels; 0; v_L/s; v_R/s] of shape (1 603, B), contiguous."""
        b = images.shape[0]
        a = torch.empty(N_PIXELS + 3, b, dtype=torch.float32, device=images.device)
        a[:N_PIXELS] = images.reshape(b, N_PIXELS).T
        a[N_PIXELS] = 0.0
        a[N_PIXELS + 1 :] = commands.T / float(self.speed_scale)
        return a

    def _forward_active(self, a: torch.Tensor) -> torch.Tensor:
        """Outputs of the active pixels' MLPs for input matrix ``a`` (1 603, B) -> (P, B)."""
        n_in, n_p, b = self.n_inputs, self._pixels.numel(), a.shape[1]
        dev = a.device
        if b == 1 or (dev.type == "cpu" and b <= ROW_BATCH):
            return self._forward_rows(a)
        out = torch.empty(n_p, b, dtype=torch.float32, device=dev)
        if n_p == 0:  # no active pixel (e.g. a camera that never saw anything): nothing to run
            return out
        # Small batches: bigger chunks (fewer, larger matmuls); the gathered block stays at
        # about 256 KB either way. A GPU has no such cache: it takes up to 64 MB per chunk.
        if dev.type == "cpu":
            c = min(n_p, max(self.chunk_pixels, 65536 // (n_in * b)))
        else:
            c = max(1, min(n_p, (1 << 24) // (n_in * b)))
        buf = torch.empty(min(c, n_p) * n_in * b, dtype=torch.float32, device=dev)
        for p0 in range(0, n_p, c):
            p1 = min(p0 + c, n_p)
            k = p1 - p0
            x = torch.index_select(
                a, 0, self._index[p0 * n_in : p1 * n_in], out=buf[: k * n_in * b].view(-1, b)
            ).view(k, n_in, b)
            h = torch.baddbmm(self.bias_in_[p0:p1, :, None], self.weights_in_[p0:p1], x)
            h.sigmoid_()
            y = torch.baddbmm(
                self.bias_out_[p0:p1, None, None], self.weights_out_[p0:p1, None, :], h
            )
            out[p0:p1] = y[:, 0, :]
        return out

    def _derived_weights(self, name: str, derive: Callable[[torch.Tensor], torch.Tensor]) -> Any:
        """``derive(φ)`` cached under ``name`` until φ (``weights_in_``) changes."""
        w = self.weights_in_
        key = (w.data_ptr(), w._version)
        cache = self.__dict__.setdefault("_derived_cache", {})
        if name not in cache or cache[name][0] != key:
            cache[name] = (key, derive(w))
        return cache[name][1]

    def _transposed_weights(self) -> torch.Tensor:
        """φ as (P, 123, n_hidden) (single-image path)."""
        return self._derived_weights("transposed", lambda w: w.transpose(1, 2).contiguous())

    def _motor_weights(self) -> torch.Tensor:
        """φ's two motor columns as a contiguous (P, H, 2) (expansion path)."""
        return self._derived_weights("motor", lambda w: w[:, :, self.n_inputs - 2 :].contiguous())

    def _forward_hidden_rows(self, a: torch.Tensor) -> torch.Tensor:
        """Hidden pre-activations (P, B, H) of input matrix ``a`` (1 603, B), B small.

        Each image's 123 inputs per pixel are gathered with the one shared index into a
        (B, P, 123) block, read as (P, B, 123) (a strided batch): one (B × 123) @ (123 × H)
        product per pixel, every pixel's weights read once for the whole batch.
        """
        n_in, n_p, b = self.n_inputs, self._pixels.numel(), a.shape[1]
        wt = self._transposed_weights()
        cols = a.T.contiguous() if b > 1 else a.view(1, -1)
        x = torch.empty(b, n_p * n_in, dtype=torch.float32, device=a.device)
        for i in range(b):
            torch.index_select(cols[i], 0, self._index, out=x[i])
        return torch.baddbmm(self.bias_in_[:, None, :], x.view(b, n_p, n_in).transpose(0, 1), wt)

    def _predict_fused(self, x: torch.Tensor, m: torch.Tensor) -> torch.Tensor:
        """:meth:`predict` of a few CPU images in one pass of the fused kernel (issue 17)."""
        fused = self.__dict__.get("_fused_arrays")
        key = tuple((t.data_ptr(), t._version) for t in (*self._params(), self._index))
        if fused is None or fused[0] != key:
            weights, index = cpu_kernels.padded_pixel_mlp(
                [t.detach().numpy() for t in self._params()],
                self._index.numpy().reshape(self._pixels.numel(), self.n_inputs),
                zero_column=N_PIXELS,
            )
            fused = (key, weights, index, self._pixels.numpy(), self._constant_flat.numpy())
            self._fused_arrays = fused
        b = x.shape[0]
        images = x.detach().reshape(b, N_PIXELS).numpy()
        out = cpu_kernels.pixel_mlp_images(
            images, m.detach().numpy(), float(self.speed_scale), *fused[1:]
        )
        return torch.from_numpy(out).view(b, SIZE, SIZE)

    def _forward_rows(self, a: torch.Tensor) -> torch.Tensor:
        """Outputs (P, B) of a small batch: row vectors × (123, H) per pixel (see the module)."""
        h = self._forward_hidden_rows(a).sigmoid_()
        return (h * self.weights_out_[:, None, :]).sum(2) + self.bias_out_[:, None]

    def _compose(self, active_out: torch.Tensor) -> torch.Tensor:
        """Scatter (P, B) active outputs and the constants into images (B, 40, 40)."""
        b = active_out.shape[1]
        img = self._constant_flat.expand(b, N_PIXELS).clone()
        img[:, self._pixels] = active_out.T
        return img.view(b, SIZE, SIZE)

    @torch.no_grad()
    def predict(self, images: Any, commands: Any) -> torch.Tensor:
        """Predict the next image of each (image, command) pair (one step of Eq. 1).

        Args:
            images: [B, 40, 40] (or [40, 40]) torch tensor or NumPy array, values in [0, 1].
            commands: [B, 2] (or [2]) wheel speeds (v_L, v_R) in mm/s.

        Returns:
            float32 torch tensor [B, 40, 40] (the raw linear outputs; not clipped).
        """
        self._check_is_fitted()
        dev = self.device
        back = images.device if isinstance(images, torch.Tensor) else torch.device("cpu")
        x = _as_tensor(images, "images", (SIZE, SIZE), dev)
        m = _as_tensor(commands, "commands", (2,), dev)
        if m.shape[0] != x.shape[0]:
            raise ConfigError(
                f"PixelForwardModel.predict: {x.shape[0]} images but {m.shape[0]} commands"
            )
        if self._pixels.numel() and cpu_kernels.use_fused(dev, x.shape[0]):
            return self._predict_fused(x, m).to(back)
        return self._compose(self._forward_active(self._input_matrix(x, m))).to(back)

    @torch.no_grad()
    def predict_expand(self, image: Any, commands: Any) -> torch.Tensor:
        """Predict one image under K candidate commands (a level of a search tree).

        The neighbourhood part of every hidden unit's input is computed once and shared by all
        candidates; only the two motor weights and the output layer run per candidate. The
        result equals ``predict(image.expand(K, 40, 40), commands)`` up to rounding.

        Args:
            image: [40, 40] (or [1, 40, 40]) image.
            commands: [K, 2] wheel speeds in mm/s.

        Returns:
            float32 tensor [K, 40, 40].
        """
        self._check_is_fitted()
        dev = self.device
        back = image.device if isinstance(image, torch.Tensor) else torch.device("cpu")
        x = _as_tensor(image, "image", (SIZE, SIZE), dev)
        if x.shape[0] != 1:
            raise ConfigError(f"predict_expand takes one image; got {x.shape[0]}")
        m = _as_tensor(commands, "commands", (2,), dev) / float(self.speed_scale)
        n_p, h_n, k = self._pixels.numel(), self.n_hidden, m.shape[0]
        a = self._input_matrix(x, torch.zeros(1, 2, device=dev))
        base = self._forward_hidden_rows(a)[:, 0]  # (P, H): the shared neighbourhood part + bias
        # One GEMM per chunk: z = [φ_L, φ_R, base] (c·H, 3) @ [v_L; v_R; 1] (3, K).
        w3 = torch.cat([self._motor_weights(), base[:, :, None]], dim=2).view(n_p * h_n, 3)
        m3 = torch.cat([m.T, torch.ones(1, k, device=dev)]).contiguous()
        out = torch.empty(n_p, k, dtype=torch.float32, device=dev)
        # ~128 pixels per chunk at K = 1 024 (a 7.5 MB hidden block): fewer, larger calls;
        # the Python overhead of small chunks costs more than the cache misses of large ones.
        c = max(1, min(n_p, (1 << 21) // (h_n * k)))
        zbuf = torch.empty(min(c, n_p) * h_n * k, dtype=torch.float32, device=dev)
        for p0 in range(0, n_p, c):
            p1 = min(p0 + c, n_p)
            z = torch.mm(w3[p0 * h_n : p1 * h_n], m3, out=zbuf[: (p1 - p0) * h_n * k].view(-1, k))
            z.sigmoid_()
            torch.baddbmm(
                self.bias_out_[p0:p1, None, None],
                self.weights_out_[p0:p1, None, :],
                z.view(p1 - p0, h_n, k),
                out=out[p0:p1].view(p1 - p0, 1, k),
            )
        return self._compose(out).to(back)

    # ------------------------------------------------------------------ reference
    @torch.no_grad()
    def predict_loop(self, image: Any, command: Any) -> torch.Tensor:
        """Reference implementation: one separate MLP (Eq. 1) per pixel, in a Python loop.

        Slow (1 600 tiny MLPs); used by the tests and the benchmarks as the baseline.

        Args:
            image: [40, 40] image.
            command: [2] wheel speeds in mm/s.

        Returns:
            float32 tensor [40, 40].
        """
        self._check_is_fitted()
        dev = self.device
        x = torch.as_tensor(image, dtype=torch.float32).to(dev).reshape(SIZE, SIZE)
        v = torch.as_tensor(command, dtype=torch.float32).to(dev).reshape(2)
        v = v / float(self.speed_scale)
        r = self.radius
        padded = torch.zeros(SIZE + 2 * r, SIZE + 2 * r, device=dev)
        padded[r : r + SIZE, r : r + SIZE] = x
        out = self._constant_flat.clone().view(SIZE, SIZE)
        for k, p in enumerate(self._pixels.tolist()):
            i, j = divmod(p, SIZE)
            inp = torch.cat([padded[i : i + 2 * r + 1, j : j + 2 * r + 1].reshape(-1), v])
            hidden = torch.sigmoid(self.weights_in_[k] @ inp + self.bias_in_[k])
            out[i, j] = self.bias_out_[k] + self.weights_out_[k] @ hidden
        return out.cpu()

    # ------------------------------------------------------------------ training
    def _init_weights(self, n_p: int, rng: np.random.Generator, device: torch.device) -> None:
        # Drawn on the CPU and moved: the same initial weights on every device.
        gen = torch.Generator().manual_seed(spawn_seed(rng))
        r = float(self.init_range)

        def u(*shape: int) -> torch.Tensor:
            return ((torch.rand(*shape, generator=gen, dtype=torch.float32) * 2 - 1) * r).to(device)

        h, n_in = self.n_hidden, self.n_inputs
        self.weights_in_ = u(n_p, h, n_in)
        self.bias_in_ = u(n_p, h)
        self.weights_out_ = u(n_p, h)
        self.bias_out_ = u(n_p)

    def _params(self) -> list[torch.Tensor]:
        return [self.weights_in_, self.bias_in_, self.weights_out_, self.bias_out_]

    def _make_tiles(
        self, frames: np.ndarray, src: np.ndarray, dst: np.ndarray, cmd: np.ndarray
    ) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Split patterns into tiles: (A (1 604, n) contiguous, targets (P, n)).

        ``A`` is :meth:`_input_matrix` plus a row of ones (the packed layout's bias input).
        Built on the CPU and moved to the model's device once (not once per epoch).
        """
        tiles = []
        t = self.tile_patterns
        dev = self.device
        pix = self._pixels.cpu().numpy()
        flat = frames.reshape(frames.shape[0], N_PIXELS)
        for s in range(0, src.shape[0], t):
            sl = slice(s, s + t)
            a = self._input_matrix(
                torch.from_numpy(frames[src[sl]]), torch.from_numpy(np.ascontiguousarray(cmd[sl]))
            )
            a = torch.cat([a, torch.ones(1, a.shape[1])])
            tgt = torch.from_numpy(np.ascontiguousarray(flat[dst[sl]][:, pix].T))
            tiles.append((a.to(dev), tgt.to(dev)))
        return tiles

    def _packed_shape(self) -> tuple[int, int]:
        """(hidden units, inputs) of the packed layout: H + 1 and 124 rounded up to 8."""
        return self.n_hidden + 1, -(-(self.n_inputs + 1) // 8) * 8

    def _pack(self) -> list[torch.Tensor]:
        """The training parameters [W (P, H', K'), β' (P, H'), α (P,)] (module docstring).

        Copies of the current weights; :meth:`_unpack` writes them back.
        """
        n_p, h, n_in = self._pixels.numel(), self.n_hidden, self.n_inputs
        hp, kp = self._packed_shape()
        dt, dev = self.weights_in_.dtype, self.weights_in_.device
        w = torch.zeros(n_p, hp, kp, dtype=dt, device=dev)
        w[:, :h, :n_in] = self.weights_in_
        w[:, :h, n_in] = self.bias_in_
        beta = torch.zeros(n_p, hp, dtype=dt, device=dev)
        beta[:, :h] = self.weights_out_
        return [w, beta, self.bias_out_.clone()]

    def _unpack(self, packed: list[torch.Tensor]) -> None:
        """Set the model's weights from packed training parameters (contiguous copies)."""
        w, beta, alpha = packed
        h, n_in = self.n_hidden, self.n_inputs
        self.weights_in_ = w[:, :h, :n_in].contiguous()
        self.bias_in_ = w[:, :h, n_in].contiguous()
        self.weights_out_ = beta[:, :h].contiguous()
        self.bias_out_ = alpha.clone()

    def _packed_index(self) -> torch.Tensor:
        """Gather index of the packed layout: per pixel its 123 inputs, the ones row, zeros.

        Built once per structure (:meth:`_set_structure` resets it), not once per epoch.
        """
        if getattr(self, "_packed_idx", None) is None:
            self._packed_idx = self._build_packed_index()
        return self._packed_idx

    def _build_packed_index(self) -> torch.Tensor:
        n_p, n_in = self._pixels.numel(), self.n_inputs
        kp = self._packed_shape()[1]
        idx = torch.full((n_p, kp), N_PIXELS, dtype=torch.int64, device=self._index.device)
        idx[:, :n_in] = self._index.view(n_p, n_in)
        idx[:, n_in] = N_PIXELS + 3  # the ones row of _make_tiles
        return idx.reshape(-1)

    def loss_and_grad(
        self, tiles: list[tuple[torch.Tensor, torch.Tensor]], *, grad: bool = True
    ) -> tuple[float, list[torch.Tensor]]:
        """Loss L = ½ Σ_patterns Σ_active pixels (f_p − t_p)² and its gradients.

        Args:
            tiles: from :meth:`_make_tiles`.
            grad: also compute gradients (otherwise an empty list is returned).

        Returns:
            ``(L, [dL/dφ, dL/db, dL/dβ, dL/dα])`` with the shapes of :meth:`_params`.
        """
        loss, g = self._loss_and_packed_grad(tiles, self._pack(), grad=grad)
        if not grad:
            return loss, []
        h, n_in = self.n_hidden, self.n_inputs
        return loss, [
            g[0][:, :h, :n_in].contiguous(),
            g[0][:, :h, n_in].contiguous(),
            g[1][:, :h].contiguous(),
            g[2],
        ]

    def _loss_and_packed_grad(
        self,
        tiles: list[tuple[torch.Tensor, torch.Tensor]],
        packed: list[torch.Tensor],
        *,
        grad: bool = True,
    ) -> tuple[float, list[torch.Tensor]]:
        """:meth:`loss_and_grad` on packed parameters (:meth:`_pack`); gradients packed too.

        Hand-written back-propagation through Eq. 1, over tiles of ``chunk_pixels`` pixels ×
        ``tile_patterns`` patterns with preallocated buffers (no autograd, and the
        N × 1 600 × 123 input tensor is never materialised). On the CPU the chunks are
        ``chunk_pixels`` pixels (cache-sized gathers) and the loss is summed on the host; on
        another device one chunk takes up to 512 MB of gathered inputs and the loss is summed
        there, read once at the end (no host round trip inside the epoch).
        """
        w_in, w_out, b_out = packed
        n_p, (h_n, n_in) = self._pixels.numel(), self._packed_shape()
        index = self._packed_index()
        dt, dev = w_in.dtype, w_in.device
        on_cpu = dev.type == "cpu"
        max_n = max(a.shape[1] for a, _ in tiles)
        c = self.chunk_pixels if on_cpu else max(1, min(n_p, (1 << 27) // (n_in * max_n)))
        g = [torch.zeros_like(p) for p in packed] if grad else []
        total = 0.0
        total_dev = None if on_cpu else torch.zeros((), dtype=torch.float64, device=dev)
        cmax = min(c, n_p)
        xbuf = torch.empty(cmax * n_in * max_n, dtype=dt, device=dev)
        hbuf = torch.empty(cmax * h_n * max_n, dtype=dt, device=dev)
        dbuf = torch.empty(cmax * h_n * max_n, dtype=dt, device=dev)
        ybuf = torch.empty(cmax * max_n, dtype=dt, device=dev)
        for p0 in range(0, n_p, c):
            p1 = min(p0 + c, n_p)
            k = p1 - p0
            idx = index[p0 * n_in : p1 * n_in]
            for a, tgt in tiles:
                n = a.shape[1]
                x = torch.index_select(a, 0, idx, out=xbuf[: k * n_in * n].view(-1, n))
                x = x.view(k, n_in, n)
                hid = hbuf[: k * h_n * n].view(k, h_n, n)
                torch.bmm(w_in[p0:p1], x, out=hid)  # the biases come from the ones row
                hid.sigmoid_()
                y = ybuf[: k * n].view(k, 1, n)
                torch.baddbmm(b_out[p0:p1, None, None], w_out[p0:p1, None, :], hid, out=y)
                err = y[:, 0, :]
                err.sub_(tgt[p0:p1])
                sq = torch.dot(err.reshape(-1), err.reshape(-1))
                if total_dev is None:
                    total += 0.5 * float(sq)
                else:
                    total_dev.add_(sq.double(), alpha=0.5)
                if not grad:
                    continue
                g[2][p0:p1] += err.sum(dim=1)
                # u = e h: its sum over patterns is dL/dβ (5x faster than a GEMV per pixel)
                u = dbuf[: k * h_n * n].view(k, h_n, n)
                torch.mul(hid, err[:, None, :], out=u)
                g[1][p0:p1] += u.sum(dim=2)
                # u ← e h (1 − h) = dL/dz / β: β is constant within the epoch, so the
                # weight gradient is scaled by it once, after the loop (two passes fewer)
                u.addcmul_(hid, u, value=-1.0)
                g[0][p0:p1].baddbmm_(u, x.transpose(1, 2))
        if grad:
            g[0].mul_(w_out[:, :, None])  # dL/dW = β · Σ e h (1 − h) xᵀ; 0 for the padding unit
            g[1][:, self.n_hidden :] = 0.0  # the padding unit's β stays zero
        if total_dev is not None:
            total = float(total_dev)
        return total, g

    def fit(
        self,
        dataset: Any,
        *,
        checkpoint_dir: str | os.PathLike | None = None,
        checkpoint_every: int = 50,
        callback: Callable[[int, TrainingHistory], None] | None = None,
        device: Any = None,
    ) -> PixelForwardModel:
        """Train the per-pixel MLPs on a P1 exploration dataset with full-batch RPROP.

        Args:
            dataset: a ``Dataset`` (docs/INTERFACES.md) with ``frames`` (F, 40, 40), ``src``,
                ``dst`` (N,), ``commands`` (N, 2) mm/s and ``sequence`` (N,) (used only when
                ``held_out`` > 0).
            checkpoint_dir: write checkpoints here every ``checkpoint_every`` epochs; a
                matching checkpoint found there is resumed, and the result is bit-identical to
                an uninterrupted fit.
            checkpoint_every: epochs between checkpoints.
            callback: ``callback(epoch, history)`` after every epoch (may raise to stop).
            device: where to train (``"cpu"``, ``"cuda"``, ``"auto"`` or a ``torch.device``;
                ``None``: :func:`~anticipation.device.default_device`). The model stays there.

        Returns:
            ``self``.
        """
        self._validate_params()
        dev = resolve_device(device, where="PixelForwardModel.fit")
        frames, src, dst, cmd = _pattern_arrays(dataset)
        rng = resolve_rng(self.seed)
        self.data_hash_ = dataset_hash(frames, src, dst, cmd)
        train_idx = np.arange(src.shape[0])
        held_idx = np.zeros(0, dtype=np.int64)
        if self.held_out > 0:
            seq = np.asarray(getattr(dataset, "sequence", np.arange(src.shape[0])))
            train_idx, held_idx = held_out_split(seq, self.held_out, rng, "PixelForwardModel")
        targets = frames[dst[train_idx]].reshape(-1, N_PIXELS)
        std = targets.std(axis=0)
        self._set_structure(std > self.skip_tol, dev)
        self.constant_ = targets.mean(axis=0).reshape(SIZE, SIZE).astype(np.float32)
        self._constant_flat = torch.from_numpy(self.constant_.ravel().copy()).to(dev)
        self.__dict__.pop("_derived_cache", None)
        self._init_weights(self._pixels.numel(), rng, dev)
        tiles = self._make_tiles(frames, src[train_idx], dst[train_idx], cmd[train_idx])
        n_train = train_idx.size
        rprop = {
            "variant": self.variant,
            "eta_plus": self.eta_plus,
            "eta_minus": self.eta_minus,
            "delta0": self.delta0,
            "delta_max": self.delta_max,
            "delta_min": self.delta_min,
        }

        packed = self._pack()

        def train_step() -> tuple[float, list[torch.Tensor]]:
            loss, grads = self._loss_and_packed_grad(tiles, packed)
            return 2.0 * loss / (n_train * N_PIXELS), grads

        def held_loss() -> float:
            # Over all 1 600 pixels: a pixel skipped on the training data may still err here.
            self._unpack(packed)
            total = 0.0
            for s in range(0, held_idx.size, self.tile_patterns):
                sel = held_idx[s : s + self.tile_patterns]
                pred = self.predict(frames[src[sel]], cmd[sel])
                total += float(((pred - torch.from_numpy(frames[dst[sel]])) ** 2).sum())
            return total / (held_idx.size * N_PIXELS)

        def on_epoch(epoch: int, history: TrainingHistory) -> None:
            self._unpack(packed)  # the callback sees the model as it stands
            callback(epoch, history)

        with torch.no_grad():
            self.history_ = train_full_batch(
                packed,
                train_step,
                epochs=self.epochs,
                rprop=rprop,
                held_out_loss=held_loss if held_idx.size else None,
                eval_every=self.eval_every,
                patience=self.patience,
                checkpoint_dir=checkpoint_dir,
                checkpoint_every=checkpoint_every,
                fingerprint={
                    "model": {k: v for k, v in self._hyper().items() if k != "progress"},
                    "data_hash": self.data_hash_,
                    "layout": "packed (H+1) x 128",
                },
                callback=None if callback is None else on_epoch,
                progress=self.progress,
                desc="forward model (RPROP)",
            )
        self._unpack(packed)
        return self

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """Write the model directory (``weights.safetensors`` + ``manifest.json``)."""
        self._check_is_fitted()
        tensors = {
            "active": torch.from_numpy(self.active_.astype(np.uint8)),
            "constant": torch.from_numpy(self.constant_),
            "weights_in": self.weights_in_,
            "bias_in": self.bias_in_,
            "weights_out": self.weights_out_,
            "bias_out": self.bias_out_,
        }
        seed = self.seed if isinstance(self.seed, int) else None
        return save_model_dir(
            path,
            KIND,
            tensors,
            self._hyper(),
            seed=seed,
            data_hash=getattr(self, "data_hash_", None),
            extra={"history": self.history_.to_json() if hasattr(self, "history_") else None},
        )

    @classmethod
    def load(cls, path: str | os.PathLike, device: Any = None) -> PixelForwardModel:
        """Read a model directory written by :meth:`save` onto ``device``.

        ``device``: ``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device`` or ``None`` (the
        default device, :func:`~anticipation.device.default_device`).

        Raises:
            ModelFileError: wrong kind, corrupted or mismatched files (see ``models/io.py``),
                or hyperparameters that do not fit the stored shapes.
        """
        tensors, manifest = load_model_dir(path, KIND)
        hyper = manifest.get("hyperparameters", {})
        try:
            model = cls(**hyper)
            model._validate_params()
        except (TypeError, ConfigError) as exc:
            raise ModelFileError(
                f"{Path(path) / 'manifest.json'}: field 'hyperparameters' is invalid ({exc})"
            ) from exc
        active = tensors["active"].numpy().astype(bool)
        n_p = int(active.sum())
        expect = {
            "active": (SIZE, SIZE),
            "constant": (SIZE, SIZE),
            "weights_in": (n_p, model.n_hidden, model.n_inputs),
            "bias_in": (n_p, model.n_hidden),
            "weights_out": (n_p, model.n_hidden),
            "bias_out": (n_p,),
        }
        for name, shape in expect.items():
            if tuple(tensors[name].shape) != shape:
                raise ModelFileError(
                    f"{Path(path) / 'weights.safetensors'}: tensor {name!r} has shape "
                    f"{tuple(tensors[name].shape)}; the manifest's hyperparameters and 'active' "
                    f"imply {shape}"
                )
        dev = resolve_device(device, where="PixelForwardModel.load")
        model._set_structure(active, dev)
        model.constant_ = tensors["constant"].numpy().astype(np.float32)
        model._constant_flat = torch.from_numpy(model.constant_.ravel().copy()).to(dev)
        for name in ("weights_in", "bias_in", "weights_out", "bias_out"):
            t = tensors[name].to(device=dev, dtype=torch.float32).contiguous()
            setattr(model, name + "_", t)
        model.data_hash_ = manifest.get("data_hash")
        hist = manifest.get("extra", {}).get("history")
        if hist:
            model.history_ = TrainingHistory.from_json(hist)
        return model
