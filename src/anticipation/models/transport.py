"""A transport forward model: the next image is the current one, moved (beyond P1's Eq. 1).

P1's per-pixel MLP (Eq. 1) re-synthesises every pixel's value; an obstacle survives a step only
if 1 600 regressions agree to rebuild it, and in turns they fade it a little every step. Here
each pixel of the next image is instead a *motor-conditioned convex combination* of its input
neighbourhood, as in action-conditioned video prediction (Finn, Goodfellow & Levine 2016, DNA)::

    y_p = Σ_{o ∈ N(p)} w_{p,o}(v) · x_{p+o}  +  w_{p,∗}(v) · a_p
    w_{p,·}(v) = softmax_o( Σ_f Θ_{p,o,f} φ_f(v) )

over P1's 11 × 11 window N(p) (zeros outside the image, as for Eq. 1), optionally plus one
*appearance* source ∗ with a learned value a_p ∈ [0, 1] for what enters the view (off by
default: it fades content along a chain; see the validation results at the end). By default
each pixel's window logits are a Gaussian over the window whose centre and width move with
the command ("Kernels" below). A per-pixel *reaction*
then pushes grey values away from 1/2, towards "free" or "obstacle"::

    y'_p = y_p + ρ_p · y_p (1 − y_p) (2 y_p − 1),      ρ_p ∈ [0, 1]

(monotone on [0, 1] for ρ ≤ 1, fixed points 0, 1/2 and 1): a sub-pixel shift spreads an
obstacle's mass over more pixels than it covers, and without the reaction a chain of shifts is a
diffusion that fades every obstacle below the obstacle threshold; transport plus reaction keeps a
moving blob compact (a reaction-diffusion front). ρ is learned; ρ = 0 is pure transport.

The weights depend only on the pixel and the wheel speeds v = (v_L, v_R), through the quadratic
features φ(v) = (1, u_L, u_R, u_L², u_L u_R, u_R²) of u = v / ``speed_scale``. Why these: a Gaussian
kernel whose centre moves linearly with v has log-weights linear in v (the shift's square is
the same for every source and cancels in the softmax), so the linear terms already say "the
content at p came from p − J_p v"; the quadratic terms let the shift bend (turn rates are not
linear in the wheel speeds at 2 s) and the kernel widen or narrow with speed.

What follows from the form, and why it was chosen:

* **Mass moves, it does not fade.** Before the reaction, outputs are convex combinations of
  inputs, and the reaction maps [0, 1] onto itself, so values stay in [0, 1] and an obstacle's
  grey mass is carried to where the movement takes it; what blur is left, the patch denoiser
  undoes (P1 Fig. 2's chain is unchanged).
* **Learned from exploration only.** Θ and a are fitted to the same (x_t, v, x_t+1) patterns
  as Eq. 1; nothing about the camera, the ego-motion or the scene is built in (the flat-world
  shift of ``p1.onestep`` stays a baseline, not a part of the model).
* **Chains trained as chains.** Besides the one-step loss, the loss of *open-loop* rollouts
  along each constant-command exploration sequence (the model fed its own predictions, up to
  four steps) is minimised (Venkatraman, Hebert & Bagnell 2015, "data as demonstrator"), so
  that the blur a step makes is paid for in the steps after it.
* **A nearly convex fitting problem.** Without the reaction, the one-step loss of each pixel is
  a multinomial logistic regression in Θ; full-batch RPROP (P1's optimiser, with the checkpoints
  and resume of :mod:`anticipation.models.training`) converges in a few hundred epochs.
* **Cheap to run.** Weights depend on the command only, so a batch computes them once per
  distinct command (a search level has two): a step costs ~1 600 × 122 multiply-adds per image.

Pixels whose training target never varies beyond sensor noise (``skip_tol``) predict their
training mean, as in :class:`~anticipation.models.pixel_mlp.PixelForwardModel`.

Kernels. With ``kernel="free"`` each of the 121 × 6 logits of a pixel is its own parameter.
``kernel="gaussian"`` (the default) constrains them to Θ_{p,o,f} = α_{p,f} o_row + β_{p,f} o_col +
γ_{p,f} |o|²: each pixel's window weights are a Gaussian whose centre and width are functions
of φ(v), a motor-conditioned flow sampled by a Gaussian kernel (18 instead of 726 window
parameters per pixel). The saved logits have the free form either way, so every loader and
the inference code are the same.

Mass budget. The weights say where each pixel's content *comes from*; summed over the outputs
they also say how much of each source pixel's content *goes on*: its mass budget
Σ_p w_{p→j} (:meth:`TransportForwardModel.mass_budget`). A rotation on the spot passes every
pixel on exactly once (budget 1). ``mass_weight`` > 0 adds the penalty (budget − 1)² per
active source pixel and command to the training loss.

Padding. A window source outside the image holds 0 (``padding="zeros"``, free floor, as for
Eq. 1) or the nearest border pixel's value (``"edge"``): a bar of obstacle pixels that reaches
the border (a brick seen near the retina's rim) then stays attached to it when the robot
drives on, instead of being pulled inwards from the blank outside.

Sharpness. Fitted by least squares, a pixel's kernel is the *mean* over the exploration's
motion noise and sub-pixel positions: a little wider than one movement needs, and a chain of
such steps diffuses the image. At inference the logits are multiplied by ``sharpness`` (the
Gaussian kernel's variance divided by it, its centre kept): the mental step takes the likely
displacement rather than the average one. Training never sees it, so it is a choice made on
validation scenes (``docs/results/p1.md``, 2026-12-18), not fitted.

What the validation scenes said (2026-12-17, quick models; one step from the true images
under the 38 exploration commands at 16 training-arena starts, ~2 000 obstacles; 6 spin starts
in the validation arenas with 33 obstacles, 36 steps of (25, −25); the 16 validation dead
ends; ``docs/results/p1.md`` has every number). The free kernel with an appearance source (the
default before) loses 10.7-10.9 % of the obstacles in one step pooled over the commands, 58-65 %
by step 20 of the turn with the q = 5 denoiser, and misjudges 1 validation dead end. Its
mass budgets are far from 1 (10th-90th percentile 0.25-1.58 under (25, −25)): some source
pixels are dropped in a step, others copied into two or three, and over a chain the blobs
drift together into round spots. The Gaussian kernel *without* appearance source (the
defaults now) loses 5.9 % in one step, 52 % by step 20, and misjudges none; each change alone
did not help (the Gaussian kernel with the appearance source leans on it, mean weight 0.14,
which fades every obstacle geometrically along a chain; the free kernel without it loses 10.3 %
in one step). Not better either: the mass penalty (weights 0.02 and 0.1), the smoothness
penalty (1e-5, 1e-4), a chain weight of 3, and at inference sharper softmax weights
(temperature 1.5-2), ρ = 1 everywhere or Sinkhorn balancing of the budgets (1-30 iterations).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from anticipation._estimator import Estimator, InstanceOf, Interval, Options
from anticipation._seeding import resolve_rng
from anticipation.device import resolve_device
from anticipation.errors import ConfigError, ModelFileError
from anticipation.models import cpu_kernels
from anticipation.models.io import load_model_dir, save_model_dir
from anticipation.models.pixel_mlp import (
    N_PIXELS,
    SIZE,
    _as_tensor,
    _pattern_arrays,
    dataset_hash,
    held_out_split,
    neighbourhood_index,
)
from anticipation.models.training import RPROP_VARIANTS, TrainingHistory, train_full_batch

KIND = "transport"
KERNELS = ("free", "gaussian")
"""How the window logits are parameterised (:class:`TransportForwardModel`, ``kernel``)."""
PADDINGS = ("zeros", "edge")
"""What a window source outside the image holds (:class:`TransportForwardModel`, ``padding``)."""
N_FEATURES = 6
_BAND_CACHE = 16
"""Commands whose weights and band :meth:`TransportForwardModel._cached_band` keeps (~3.6 MB
each)."""
"""Motor features φ(v) = (1, u_L, u_R, u_L², u_L·u_R, u_R²)."""


def motor_features(commands: torch.Tensor, speed_scale: float) -> torch.Tensor:
    """φ(v) of commands [B, 2] (mm/s) -> [B, 6] (module docstring)."""
    u = commands / float(speed_scale)
    ul, ur = u[:, 0], u[:, 1]
    return torch.stack([torch.ones_like(ul), ul, ur, ul * ul, ul * ur, ur * ur], dim=1)


def sequence_chains(
    src: np.ndarray, dst: np.ndarray, cmd: np.ndarray, sequence: np.ndarray, step: np.ndarray
) -> list[np.ndarray]:
    """Chains of consecutive moving patterns with one command: the open-loop rollouts to train.

    Within a sequence (sorted by ``step``), pattern k + 1 continues pattern k when its source
    frame is k's target frame and its command is the same; zero-velocity patterns are left out.

    Returns:
        Pattern-index arrays of length ≥ 2, each a chain in order.
    """
    chains: list[np.ndarray] = []
    moving = np.flatnonzero(np.abs(cmd).sum(axis=1) > 0)
    order = moving[np.lexsort((step[moving], sequence[moving]))]
    cur: list[int] = []
    for i in order:
        if cur and (
            sequence[i] != sequence[cur[-1]]
            or src[i] != dst[cur[-1]]
            or not np.array_equal(cmd[i], cmd[cur[-1]])
        ):
            if len(cur) >= 2:
                chains.append(np.array(cur))
            cur = []
        cur.append(int(i))
    if len(cur) >= 2:
        chains.append(np.array(cur))
    return chains


class _BandedRows(torch.autograd.Function):
    """Output row i = (input rows i .. i + n − 1 of the row-padded image) @ band[i].

    The input rows of one output row are a contiguous block of the padded image, so the
    forward pass reads them in place (a strided view, no copy); the backward pass is written
    out because autograd's generic strided-view backward is an order of magnitude slower.
    """

    @staticmethod
    def forward(ctx: Any, padded: torch.Tensor, band: torch.Tensor, n: int) -> torch.Tensor:
        """``padded`` [b, (40 + n − 1)·40], ``band`` (40, n·40, 40) -> (40, b, 40)."""
        padded = padded.contiguous()
        ctx.save_for_backward(padded, band)
        ctx.n = n
        return torch.bmm(_rows_view(padded, n), band)

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[Any, ...]:
        """Gradients for ``padded`` and ``band``."""
        padded, band = ctx.saved_tensors
        n = ctx.n
        grad = grad.contiguous()
        g_band = g_pad = None
        if ctx.needs_input_grad[1]:
            g_band = torch.bmm(_rows_view(padded, n).transpose(1, 2), grad)
        if ctx.needs_input_grad[0]:
            g_rows = torch.bmm(grad, band.transpose(1, 2))  # (40, b, n·40)
            g_pad = torch.zeros_like(padded)
            for i in range(SIZE):
                g_pad[:, i * SIZE : (i + n) * SIZE] += g_rows[i]
        return g_pad, g_band, None


def _rows_view(padded: torch.Tensor, n: int) -> torch.Tensor:
    """(40, b, n·40) view of a contiguous row-padded image batch [b, (40 + n − 1)·40]."""
    return padded.as_strided((SIZE, padded.shape[0], n * SIZE), (SIZE, padded.shape[1], 1))


class TransportForwardModel(Estimator):
    """Per-pixel, motor-conditioned transport of the 40 × 40 retina image (module docstring).

    Args:
        radius: neighbourhood half-width (default 5: P1's 11 × 11 region).
        speed_scale: wheel speeds (mm/s) are divided by this in φ(v) (60: P1's largest).
        center_logit: initial logit of the pixel's own source (the model starts as "image
            unchanged"; an uninformed pixel stays put instead of spreading).
        init_noise: standard deviation of the Gaussian noise added to every initial logit,
            drawn from ``seed``, so that training runs with different seeds start, and end,
            in different places, as Eq. 1's random initial weights make its runs differ (0:
            the start is fixed and, with ``held_out`` 0, every seed fits the same model).
        kernel: ``"free"``: every window logit Θ_{p,o,f} is its own parameter;
            ``"gaussian"``: Θ_{p,o,f} = α_{p,f} o_row + β_{p,f} o_col + γ_{p,f} |o|², so that
            each pixel's weights are a Gaussian over its window whose centre and width move
            with the command (module docstring, "Kernels").
        appearance: include the appearance source ∗ (``False``: pure transport).
        padding: what a window source outside the image holds: ``"zeros"`` (free floor, as
            for Eq. 1) or ``"edge"`` (the nearest border pixel's value, module docstring,
            "Padding"). Models saved before this option existed were zero-padded.
        reaction: learn the per-pixel reaction ρ (``False``: ρ = 0).
        chain_weight: weight of the open-loop chain loss against the one-step loss (0: one
            step only).
        mass_weight: weight of the *mass budget* penalty: per command and active source
            pixel j, (Σ_p w_{p→j} − 1)², the total weight pixel j sends to the next image, once
            per one-step pattern (0: none). A rotation sends every pixel's content somewhere
            exactly once; a source that feeds no output drops its obstacle, one that feeds two
            doubles it (module docstring, "Mass budget").
        smooth_weight: weight of the smoothness penalty ½ Σ (Θ_p − Θ_q)² over pairs of active
            4-neighbours p, q (every logit, or every ``gaussian`` coefficient), once per
            one-step pattern (0: none): neighbouring pixels then weigh their windows alike, so
            that the mass budget stays near 1 where the flow is smooth (module docstring).
        max_chain: longest open-loop chain trained (steps; exploration sequences have ≤ 4
            moving intervals).
        epochs: full-batch RPROP epochs.
        variant, eta_plus, eta_minus, delta0, delta_max, delta_min: RPROP settings
            (:mod:`anticipation.models.training`).
        held_out: fraction of exploration sequences kept out to measure a held-out one-step
            loss (0: train on everything).
        patience: with ``held_out`` > 0, stop when the held-out loss has not improved for this
            many epochs (``None``: run all epochs); the best held-out weights are kept.
        eval_every: epochs between held-out evaluations.
        skip_tol: pixels whose training target varies less than this predict their mean.
        tile_patterns: patterns per autograd tile (memory only; results do not depend on it).
        seed: int, NumPy generator or ``None``; drives the held-out split.
        progress: show progress bars (``None``: only on a terminal).

    Attributes:
        active_: bool (40, 40), the pixels that are transported.
        constant_: float32 (40, 40), the prediction of the other pixels.
        logits_: float32 (P, S, 6), Θ: per active pixel, per source (the (2r + 1)² window in
            row-major offset order, then ∗), the weights of φ(v).
        appearance_: float32 (P,), a_p ∈ [0, 1].
        reaction_: float32 (P,), ρ_p ∈ [0, 1] (zeros without ``reaction``).
        history_: the :class:`~anticipation.models.training.TrainingHistory`.
        data_hash_: content hash of the training patterns.
    """

    _parameter_constraints: ClassVar[dict[str, list]] = {
        "radius": [Interval(int, 1, 19)],
        "speed_scale": [Interval(float, 0, None, closed="neither")],
        "center_logit": [Interval(float, 0, 20)],
        "init_noise": [Interval(float, 0, 10)],
        "kernel": [Options(KERNELS)],
        "appearance": [InstanceOf((bool,))],
        "padding": [Options(PADDINGS)],
        "sharpness": [Interval(float, 0, 100, closed="right")],
        "reaction": [InstanceOf((bool,))],
        "chain_weight": [Interval(float, 0, None)],
        "mass_weight": [Interval(float, 0, None)],
        "smooth_weight": [Interval(float, 0, None)],
        "max_chain": [Interval(int, 1, 50)],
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
        "tile_patterns": [Interval(int, 1, None)],
        "seed": [Interval(int, 0, None), InstanceOf((np.random.Generator,), allow_none=True)],
        "progress": [InstanceOf((bool,), allow_none=True)],
    }

    def __init__(
        self,
        *,
        radius: int = 5,
        speed_scale: float = 60.0,
        center_logit: float = 6.0,
        init_noise: float = 0.1,
        kernel: str = "gaussian",
        appearance: bool = False,
        padding: str = "zeros",
        sharpness: float = 1.0,
        reaction: bool = True,
        chain_weight: float = 1.0,
        mass_weight: float = 0.0,
        smooth_weight: float = 0.0,
        max_chain: int = 4,
        epochs: int = 200,
        variant: str = "rprop+",
        eta_plus: float = 1.2,
        eta_minus: float = 0.5,
        delta0: float = 0.05,
        delta_max: float = 1.0,
        delta_min: float = 1e-6,
        held_out: float = 0.0,
        patience: int | None = None,
        eval_every: int = 10,
        skip_tol: float = 0.01,
        tile_patterns: int = 256,
        seed: int | np.random.Generator | None = 0,
        progress: bool | None = None,
    ) -> None:
        self.radius = radius
        self.speed_scale = speed_scale
        self.center_logit = center_logit
        self.init_noise = init_noise
        self.kernel = kernel
        self.appearance = appearance
        self.padding = padding
        self.sharpness = sharpness
        self.reaction = reaction
        self.chain_weight = chain_weight
        self.mass_weight = mass_weight
        self.smooth_weight = smooth_weight
        self.max_chain = max_chain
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
        self.tile_patterns = tile_patterns
        self.seed = seed
        self.progress = progress

    # ------------------------------------------------------------------ structure
    @property
    def n_window(self) -> int:
        """Window sources per pixel: (2·radius + 1)² (P1's 121)."""
        return (2 * self.radius + 1) ** 2

    def _set_structure(self, active: np.ndarray, device: torch.device | None = None) -> None:
        dev = torch.device("cpu") if device is None else device
        self.active_ = np.asarray(active, dtype=bool).reshape(SIZE, SIZE)
        pixels = np.flatnonzero(self.active_.ravel())
        self._pixels = torch.from_numpy(pixels).to(dev)
        r, n = self.radius, 2 * self.radius + 1
        i, j = np.divmod(pixels, SIZE)
        dy, dx = np.divmod(np.arange(n * n), n)
        row, col = i[:, None] + dy[None, :] - r, j[:, None] + dx[None, :] - r
        if self.padding == "edge":
            # a source outside the image reads the nearest border pixel
            row, col = np.clip(row, 0, SIZE - 1), np.clip(col, 0, SIZE - 1)
            idx = row * SIZE + col
        else:
            idx = neighbourhood_index(self.radius)[pixels, : self.n_window]
        self._index = torch.from_numpy(np.ascontiguousarray(idx)).to(dev)  # (P, K)
        # Banded layout: output row i reads the input rows i − r .. i + r (zero-padded), so
        # the step is one (rows, b, (2r + 1)·40) x (rows, (2r + 1)·40, 40) batched GEMM. Each
        # (pixel, window source) lands at one entry of that (rows, (2r + 1)·40, 40) matrix;
        # with zero padding, sources left or right of the image have no entry (their input is
        # zero); with edge padding, several sources of a border pixel share its entry.
        inside = (col >= 0) & (col < SIZE)
        band_row = row - i[:, None] + r  # the source's row within the output row's block
        pos = (i[:, None] * (n * SIZE) + band_row * SIZE + col) * SIZE + j[:, None]
        self._band_src = torch.from_numpy(np.flatnonzero(inside.ravel())).to(dev)
        self._band_pos = torch.from_numpy(pos.ravel()[inside.ravel()]).to(dev)
        self.__dict__.pop("_band_cache", None)
        self.__dict__.pop("_pairs", None)

    @property
    def device(self) -> torch.device:
        """The device the fitted weights (or, before ``fit``, the structure) are on."""
        for name in ("logits_", "_pixels"):
            t = getattr(self, name, None)
            if isinstance(t, torch.Tensor):
                return t.device
        return torch.device("cpu")

    def to(self, device: Any) -> TransportForwardModel:
        """Move the fitted model to ``device`` (``"cpu"``, ``"cuda"``, ``"auto"``); returns self.

        Raises:
            ConfigError: an unknown device, or ``cuda`` without a GPU.
        """
        dev = resolve_device(device, where="TransportForwardModel.to")
        for name in (
            "logits_",
            "appearance_",
            "reaction_",
            "_constant_flat",
            "_pixels",
            "_index",
            "_band_src",
            "_band_pos",
        ):
            t = getattr(self, name, None)
            if isinstance(t, torch.Tensor):
                setattr(self, name, t.to(dev))
        self.__dict__.pop("_band_cache", None)
        self.__dict__.pop("_pairs", None)  # rebuilt on the new device when next needed
        return self

    def _hyper(self) -> dict[str, Any]:
        params = self.get_params()
        if isinstance(params["seed"], np.random.Generator):
            params["seed"] = None
        return params

    # ------------------------------------------------------------------ the model
    def _weights(
        self, commands: torch.Tensor, logits: torch.Tensor, sharpness: float = 1.0
    ) -> torch.Tensor:
        """Source weights [U, P, S] of U commands [U, 2] (softmax over the sources).

        ``sharpness`` multiplies the logits (1 in training; :attr:`sharpness` at inference).
        """
        phi = motor_features(commands, self.speed_scale).to(logits.dtype)
        z = torch.einsum("uf,psf->ups", phi, logits)
        if sharpness != 1.0:
            z = z * float(sharpness)
        if not self.appearance:
            z = z[:, :, : self.n_window]
        return torch.softmax(z, dim=2)

    def _inference_weights(self, commands: torch.Tensor) -> torch.Tensor:
        """The fitted model's source weights [U, P, S], sharpened by :attr:`sharpness`."""
        return self._weights(commands, self.logits_, self.sharpness)

    def _band(self, w: torch.Tensor) -> torch.Tensor:
        """One command's window weights [P, S] as the banded matrix (40, (2r + 1)·40, 40)."""
        n, k = 2 * self.radius + 1, self.n_window
        band = w.new_zeros(SIZE * n * SIZE * SIZE)
        band = band.index_put(
            (self._band_pos,), w[:, :k].reshape(-1)[self._band_src], accumulate=True
        )
        return band.view(SIZE, n * SIZE, SIZE)

    def _apply_band(
        self, flat: torch.Tensor, band: torch.Tensor, w: torch.Tensor, appearance: torch.Tensor
    ) -> torch.Tensor:
        """Active pixels' next values [b, P] of images ``flat`` [b, 1 600] under one command.

        ``band`` is the command's window weights as built by :meth:`_band`, ``w`` its weights
        [P, S] (for the appearance source). Differentiable in every argument.
        """
        b = flat.shape[0]
        img = torch.nn.functional.pad(flat.view(b, SIZE, SIZE), (0, 0, self.radius, self.radius))
        y = _BandedRows.apply(img.reshape(b, -1), band, 2 * self.radius + 1)
        y = y.permute(1, 0, 2).reshape(b, N_PIXELS)[:, self._pixels]
        if self.appearance:
            y = y + w[:, self.n_window] * appearance
        return y

    def _gathered(
        self, flat: torch.Tensor, w: torch.Tensor, appearance: torch.Tensor
    ) -> torch.Tensor:
        """:meth:`_apply_band` by gathering every pixel's window, with one weight set per image.

        The reference implementation, and the fast path for one image under many commands
        (:meth:`predict_expand`). ``w`` is [b, P, S].
        """
        k = self.n_window
        padded = torch.cat([flat, flat.new_zeros(flat.shape[0], 1)], dim=1)
        x = padded[:, self._index]  # (b, P, K)
        y = (x * w[:, :, :k]).sum(2)
        if self.appearance:
            y = y + w[:, :, k] * appearance
        return y

    def _neighbour_pairs(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Indices (into the active pixels) of every pair of active right/down neighbours."""
        if "_pairs" not in self.__dict__:
            pos = np.full(N_PIXELS, -1)
            pix = self._pixels.cpu().numpy()
            pos[pix] = np.arange(pix.size)
            grid = pos.reshape(SIZE, SIZE)
            a = np.concatenate([grid[:, :-1].ravel(), grid[:-1].ravel()])
            b = np.concatenate([grid[:, 1:].ravel(), grid[1:].ravel()])
            keep = (a >= 0) & (b >= 0)
            dev = self._pixels.device
            self._pairs = (torch.from_numpy(a[keep]).to(dev), torch.from_numpy(b[keep]).to(dev))
        return self._pairs

    def _mass_budget(self, w: torch.Tensor) -> torch.Tensor:
        """Per active source pixel, the total window weight it sends under one command [P].

        ``w`` is the command's weights [P, S]. A pixel whose budget is below 1 loses part of
        its content in the step, one above 1 copies it into more pixels than it covers.
        """
        k = self.n_window
        sent = w.new_zeros(N_PIXELS + 1).index_add(0, self._index.reshape(-1), w[:, :k].reshape(-1))
        return sent[self._pixels]

    def mass_budget(self, command: Any) -> np.ndarray:
        """The learned mass budget of every pixel under ``command`` (NaN where inactive).

        Returns:
            float32 (40, 40): Σ_p w_{p→j}, the total weight each source pixel j sends to the
            next image (1 everywhere for a lossless rotation; module docstring).
        """
        self._check_is_fitted()
        c = _as_tensor(command, "command", (2,), self.device)
        with torch.no_grad():
            budget = self._mass_budget(self._inference_weights(c)[0]).cpu().numpy()
        full = np.full(N_PIXELS, np.nan, np.float32)
        full[self._pixels.cpu().numpy()] = budget
        return full.reshape(SIZE, SIZE)

    @staticmethod
    def _react(y: torch.Tensor, rho: torch.Tensor) -> torch.Tensor:
        """The reaction y + ρ y (1 − y)(2y − 1) (module docstring), per active pixel."""
        return y + rho * y * (1 - y) * (2 * y - 1)

    def _compose(self, active_out: torch.Tensor) -> torch.Tensor:
        """Next flat images [B, 1 600]: the active outputs, the constants elsewhere."""
        img = self._constant_flat.expand(active_out.shape[0], N_PIXELS)
        return img.index_copy(1, self._pixels, active_out)

    def _advance(self, flat: torch.Tensor, commands: torch.Tensor) -> torch.Tensor:
        """Next flat images of the fitted model (inference; weights cached per command)."""
        ucmd, inv = torch.unique(commands, dim=0, return_inverse=True)
        n_u, b = ucmd.shape[0], flat.shape[0]
        if n_u > max(4, b // 8):
            # many distinct commands (a planner's candidates): per-image weights, gathered
            # windows; a band per command would cost more than it saves
            w = self._inference_weights(ucmd)[inv]
            act = self._gathered(flat, w, self.appearance_)
            return self._compose(self._react(act, self.reaction_))
        act = flat.new_empty(b, self._pixels.numel())
        for u in range(n_u):
            w, band = self._cached_band(ucmd[u])
            sel = torch.nonzero(inv == u).squeeze(1)
            act[sel] = self._apply_band(flat[sel], band, w, self.appearance_)
        return self._compose(self._react(act, self.reaction_))

    def _advance_fused(self, flat: torch.Tensor, commands: torch.Tensor) -> torch.Tensor:
        """:meth:`_advance` of a few CPU images in the fused kernel (``models/cpu_kernels``)."""
        ucmd, inv = torch.unique(commands, dim=0, return_inverse=True)
        inv = inv.numpy()
        groups = []
        for u in range(ucmd.shape[0]):
            w = self._cached_weights(ucmd[u])
            rows = np.flatnonzero(inv == u).astype(np.int64)
            groups.append((rows, np.ascontiguousarray(w.numpy(), dtype=np.float32)))
        out = cpu_kernels.transport_images(
            flat.detach().numpy(),
            groups,
            self._index.numpy(),
            self._pixels.numpy(),
            self.appearance_.numpy(),
            self.reaction_.numpy(),
            self._constant_flat.numpy(),
        )
        return torch.from_numpy(out)

    def _cached_band(self, command: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(weights [P, S], band) of one command, kept for the commands used most recently.

        A rollout or a plan issues the same few commands at every step; their weights depend
        on the command only, so they are computed once. The cache is dropped when the fitted
        weights or the sharpness change.
        """
        entry = self._cache_entry(command)
        if entry[1] is None:
            entry[1] = self._band(entry[0])
        return entry[0], entry[1]

    def _cached_weights(self, command: torch.Tensor) -> torch.Tensor:
        """The weights [P, S] of one command from the cache of :meth:`_cached_band` (no band)."""
        return self._cache_entry(command)[0]

    def _cache_entry(self, command: torch.Tensor) -> list[Any]:
        """The cache's ``[weights, band or None]`` of one command, weights computed if new."""
        stamp = (self.logits_.data_ptr(), self.logits_._version, self.sharpness)
        cache = self.__dict__.setdefault("_band_cache", {})
        if cache.get("stamp") != stamp:
            cache.clear()
            cache["stamp"] = stamp
        key = tuple(float(v) for v in command)
        if key not in cache:
            if len(cache) > _BAND_CACHE:
                del cache[next(k for k in cache if k != "stamp")]
            cache[key] = [self._inference_weights(command[None])[0], None]
        return cache[key]

    @torch.no_grad()
    def predict(self, images: Any, commands: Any) -> torch.Tensor:
        """Predict the next image of each (image, command) pair.

        Args:
            images: [B, 40, 40] (or [40, 40]) torch tensor or NumPy array, values in [0, 1].
            commands: [B, 2] (or [2]) wheel speeds (v_L, v_R) in mm/s.

        Returns:
            float32 torch tensor [B, 40, 40].
        """
        self._check_is_fitted()
        dev = self.device
        back = images.device if isinstance(images, torch.Tensor) else torch.device("cpu")
        x = _as_tensor(images, "images", (SIZE, SIZE), dev)
        m = _as_tensor(commands, "commands", (2,), dev)
        if m.shape[0] != x.shape[0]:
            raise ConfigError(
                f"TransportForwardModel.predict: {x.shape[0]} images but {m.shape[0]} commands"
            )
        flat = x.reshape(x.shape[0], N_PIXELS)
        if self._pixels.numel() and cpu_kernels.use_fused(dev, flat.shape[0]):
            return self._advance_fused(flat, m).view(-1, SIZE, SIZE).to(back)
        out = torch.empty_like(flat)
        # tiles keep the gathered windows (b × P × 121 floats) in a few MB
        for s in range(0, flat.shape[0], 32):
            out[s : s + 32] = self._advance(flat[s : s + 32], m[s : s + 32])
        return out.view(-1, SIZE, SIZE).to(back)

    @torch.no_grad()
    def predict_expand(self, image: Any, commands: Any) -> torch.Tensor:
        """Predict one image under K candidate commands (a level of a search tree).

        The image's windows are gathered once and weighted by each candidate's own weights;
        equals ``predict(image.expand(K, 40, 40), commands)`` up to rounding.

        Args:
            image: [40, 40] (or [1, 40, 40]).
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
        m = _as_tensor(commands, "commands", (2,), dev)
        flat = x.reshape(1, N_PIXELS)
        windows = torch.cat([flat, flat.new_zeros(1, 1)], dim=1)[0, self._index]  # (P, K)
        out = torch.empty(m.shape[0], N_PIXELS, device=dev)
        k = self.n_window
        for s in range(0, m.shape[0], 64):  # 64 weight sets of P × S floats at a time
            w = self._inference_weights(m[s : s + 64])
            y = torch.einsum("ups,ps->up", w[:, :, :k], windows)
            if self.appearance:
                y = y + w[:, :, k] * self.appearance_
            out[s : s + 64] = self._constant_flat
            out[s : s + 64, self._pixels] = self._react(y, self.reaction_)
        return out.view(-1, SIZE, SIZE).to(back)

    def source_weights(self, command: Any) -> np.ndarray:
        """Per pixel, where its next value comes from under ``command`` (for figures).

        Returns:
            float32 (40, 40, (2r + 1)² + 1): the window weights in row-major offset order, then
            the appearance weight; zeros for inactive pixels.
        """
        self._check_is_fitted()
        c = _as_tensor(command, "command", (2,), self.device)
        with torch.no_grad():
            w = self._inference_weights(c)[0].cpu()
        full = np.zeros((N_PIXELS, self.n_window + 1), np.float32)
        full[self._pixels.cpu().numpy(), : w.shape[1]] = w.numpy()
        return full.reshape(SIZE, SIZE, -1)

    def flow(self, command: Any) -> np.ndarray:
        """Mean displacement (rows, cols) of each pixel's sources under ``command`` (px).

        The learned motion field: the content at pixel p came from p + flow[p] (window sources
        only, renormalised without the appearance weight).
        """
        w = self.source_weights(command)[..., : self.n_window]
        r = self.radius
        offs = np.arange(-r, r + 1)
        dr = np.repeat(offs, 2 * r + 1).astype(np.float32)
        dc = np.tile(offs, 2 * r + 1).astype(np.float32)
        tot = np.maximum(w.sum(axis=2), 1e-12)
        return np.stack([(w * dr).sum(2) / tot, (w * dc).sum(2) / tot], axis=2)

    # ------------------------------------------------------------------ training
    def _window_basis(self) -> torch.Tensor:
        """(K, 3) per window offset o: (o_row, o_col, |o|²), the ``gaussian`` kernel's basis."""
        r = self.radius
        dy, dx = np.divmod(np.arange(self.n_window), 2 * r + 1)
        o = np.stack([dy - r, dx - r], axis=1).astype(np.float32)
        basis = np.concatenate([o, (o**2).sum(1, keepdims=True)], axis=1)
        return torch.from_numpy(basis).to(self._pixels.device)

    def _logits_of(self, kern: torch.Tensor) -> torch.Tensor:
        """Θ [P, S, 6] from the first training parameter (itself for ``free`` kernels).

        A ``gaussian`` parameter is [P, 4, 6]: per pixel and motor feature the coefficients of
        (o_row, o_col, |o|²) over the window, then the appearance logit. With γ < 0 the window
        weights are exp(−|o − μ|² / 2σ²) / Z, centre μ = −(α, β) / 2γ and σ² = −1 / 2γ, all
        functions of φ(v) (|μ|² is the same for every source and cancels in the softmax).
        """
        if self.kernel == "free":
            return kern
        window = torch.einsum("kc,pcf->pkf", self._window_basis().to(kern.dtype), kern[:, :3])
        return torch.cat([window, kern[:, 3:4]], dim=1)

    def _init_params(self, rng: np.random.Generator) -> list[torch.Tensor]:
        n_p, s = self._pixels.numel(), self.n_window + 1
        dev = self._pixels.device
        if self.kernel == "gaussian":
            # the same start as the free kernel: own source ahead of its neighbours by
            # center_logit, the appearance source that far behind the own source
            logits = torch.zeros(n_p, 4, N_FEATURES, device=dev)
            logits[:, 2, 0] = -float(self.center_logit)
            logits[:, 3, 0] = -float(self.center_logit)
        else:
            logits = torch.zeros(n_p, s, N_FEATURES, device=dev)
            logits[:, self.n_window // 2, 0] = float(self.center_logit)
            logits[:, self.n_window, 0] = -float(self.center_logit)  # appearance starts unused
        if self.init_noise > 0:
            g = torch.Generator().manual_seed(int(rng.integers(2**63 - 1)))
            noise = torch.randn(logits.shape, generator=g) * float(self.init_noise)
            logits = logits + noise.to(dev)
        # a_p starts at the pixel's mean target: what appears is what is usually there
        app_logit = torch.logit(torch.from_numpy(self.constant_.ravel()).clamp(0.02, 0.98))
        app_logit = app_logit.to(dev)
        # ρ starts small (sigmoid(−4) ≈ 0.018): the fit decides how much reaction helps
        react_logit = torch.full((n_p,), -4.0, device=dev)
        return [logits, app_logit[self._pixels].clone(), react_logit]

    def _loss_and_grad(
        self,
        params: list[torch.Tensor],
        frames: torch.Tensor,
        groups: list[tuple[np.ndarray, tuple[np.ndarray, np.ndarray], list[np.ndarray]]],
        *,
        grad: bool = True,
    ) -> tuple[float, float, list[torch.Tensor]]:
        """Sum of squared errors of the one-step pairs and of the open-loop chains.

        Args:
            params: [Θ (or the ``gaussian`` kernel's coefficients), appearance logits,
                reaction logits] (leaf tensors).
            frames: flat frames [F, 1 600].
            groups: per distinct command ``(command (2,), (src, dst) of its one-step
                patterns, its chains' frame indices f_0..f_n, longest first)``.
            grad: also back-propagate (otherwise only the losses are computed).

        Returns:
            ``(one-step SSE, chain SSE, penalties, gradients of one-step SSE + chain_weight ·
            chain SSE + penalties)``; the penalties (mass budget and smoothness, each times
            its weight) are 0 without ``mass_weight`` and ``smooth_weight``.

        On the CPU the sums are read after each command; on another device they stay there
        until the end of the epoch (no host round trip inside it).
        """
        kern, app_logit, react_logit = params
        for p in params:
            p.grad = None
        pix, t = self._pixels, self.tile_patterns
        dev = kern.device
        on_cpu = dev.type == "cpu"
        one = chain = penalty = 0.0
        zero = None if on_cpu else torch.zeros((), dtype=torch.float64, device=dev)
        one_dev = chain_dev = penalty_dev = zero
        with torch.enable_grad():
            if self.smooth_weight > 0:
                a, b = self._neighbour_pairs()
                d = kern[a] - kern[b]
                n_patterns = sum(src.size for _, (src, _dst), _g in groups)
                loss_smooth = 0.5 * n_patterns * (d * d).sum()
                smooth = self.smooth_weight * loss_smooth
                if grad:
                    smooth.backward()
                penalty = float(smooth.detach())
            for command, (src, dst), group in groups:
                logits = self._logits_of(kern)  # per command: its graph is freed with the step
                # one command: its weights and band are built once and shared by its patterns
                w = self._weights(torch.from_numpy(command[None]).to(dev), logits)[0]
                band, app = self._band(w), torch.sigmoid(app_logit)
                loss_mass = w.new_zeros(())
                if self.mass_weight > 0:
                    e = self._mass_budget(w) - 1
                    loss_mass = 0.5 * src.size * (e * e).sum()
                rho = self._rho(react_logit)
                loss_one = loss_chain = w.new_zeros(())
                for s in range(0, src.size, t):
                    y = self._react(self._apply_band(frames[src[s : s + t]], band, w, app), rho)
                    e = y - frames[dst[s : s + t]][:, pix]
                    loss_one = loss_one + 0.5 * (e * e).sum()
                per = max(1, t // self.max_chain)
                for s in range(0, len(group) if self.chain_weight > 0 else 0, per):
                    part = group[s : s + per]  # longest first
                    lengths = np.array([len(f) - 1 for f in part])
                    cur = frames[np.array([f[0] for f in part])]
                    for k in range(1, int(lengths[0]) + 1):
                        m = int((lengths >= k).sum())
                        act = self._react(self._apply_band(cur[:m], band, w, app), rho)
                        if k >= 2:  # step 1 is one of the one-step patterns already
                            e = act - frames[np.array([f[k] for f in part[:m]])][:, pix]
                            loss_chain = loss_chain + 0.5 * (e * e).sum()
                        cur = self._constant_flat.expand(m, N_PIXELS).index_copy(1, pix, act)
                if on_cpu:
                    one += float(loss_one.detach())
                    chain += float(loss_chain.detach())
                    penalty += self.mass_weight * float(loss_mass.detach())
                else:
                    one_dev = one_dev + loss_one.detach().double()
                    chain_dev = chain_dev + loss_chain.detach().double()
                    penalty_dev = penalty_dev + self.mass_weight * loss_mass.detach().double()
                total = loss_one + self.chain_weight * loss_chain + self.mass_weight * loss_mass
                if grad and total.requires_grad:
                    total.backward()
        grads = [p.grad if p.grad is not None else torch.zeros_like(p) for p in params]
        if not on_cpu:
            one, chain, penalty = float(one_dev), float(chain_dev), penalty + float(penalty_dev)
        return one, chain, penalty, grads

    def fit(
        self,
        dataset: Any,
        *,
        checkpoint_dir: str | os.PathLike | None = None,
        checkpoint_every: int = 25,
        callback: Callable[[int, TrainingHistory], None] | None = None,
        device: Any = None,
    ) -> TransportForwardModel:
        """Fit Θ and a on a P1 exploration dataset with full-batch RPROP.

        Args:
            dataset: a ``Dataset`` with ``frames`` (F, 40, 40), ``src``, ``dst`` (N,),
                ``commands`` (N, 2) mm/s, ``sequence`` and ``step`` (N,) (docs/INTERFACES.md).
            checkpoint_dir: checkpoints every ``checkpoint_every`` epochs; a matching one there
                is resumed, bit-identical to an uninterrupted fit.
            checkpoint_every: epochs between checkpoints.
            callback: ``callback(epoch, history)`` after every epoch (may raise to stop).
            device: where to train (``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device``;
                ``None``: :func:`~anticipation.device.default_device`). The model stays there.

        Returns:
            ``self``.
        """
        self._validate_params()
        dev = resolve_device(device, where="TransportForwardModel.fit")
        frames, src, dst, cmd = _pattern_arrays(dataset)
        n = src.shape[0]
        seq = np.asarray(getattr(dataset, "sequence", np.arange(n)), dtype=np.int64)
        step = np.asarray(getattr(dataset, "step", np.zeros(n)), dtype=np.int64)
        rng = resolve_rng(self.seed)
        self.data_hash_ = dataset_hash(frames, src, dst, cmd)
        train_idx, held_idx = np.arange(n), np.zeros(0, dtype=np.int64)
        if self.held_out > 0:
            train_idx, held_idx = held_out_split(seq, self.held_out, rng, "TransportForwardModel")
        targets = frames[dst[train_idx]].reshape(-1, N_PIXELS)
        self._set_structure(targets.std(axis=0) > self.skip_tol, dev)
        self.constant_ = targets.mean(axis=0).reshape(SIZE, SIZE).astype(np.float32)
        self._constant_flat = torch.from_numpy(self.constant_.ravel().copy()).to(dev)
        flat = torch.from_numpy(np.ascontiguousarray(frames.reshape(-1, N_PIXELS))).to(dev)
        ts, td, tc = src[train_idx], dst[train_idx], np.ascontiguousarray(cmd[train_idx])
        chains = [
            (np.concatenate([[ts[c[0]]], td[c]])[: self.max_chain + 1], tc[c[0]])
            for c in sequence_chains(ts, td, tc, seq[train_idx], step[train_idx])
        ]
        groups = []
        for command in np.unique(tc, axis=0):
            mine = np.flatnonzero((tc == command).all(axis=1))
            frames_of = sorted(
                (f for f, c in chains if np.array_equal(c, command)), key=lambda f: -len(f)
            )  # stable: chains of equal length keep the dataset's order
            groups.append((command.astype(np.float32), (ts[mine], td[mine]), frames_of))
        n_chain_targets = sum(len(f) - 2 for f, _ in chains)
        n_p = self._pixels.numel()
        params = self._init_params(rng)
        for p in params:
            p.requires_grad_(True)
        norm = float(train_idx.size + self.chain_weight * n_chain_targets) * n_p

        def train_step() -> tuple[float, list[torch.Tensor]]:
            one, chain, penalty, grads = self._loss_and_grad(params, flat, groups)
            total = one + self.chain_weight * chain + penalty
            return 2.0 * total / norm, grads

        def held_loss() -> float:
            self._take(params)
            pred = self.predict(frames[src[held_idx]], cmd[held_idx])
            err = pred.numpy() - frames[dst[held_idx]]
            return float((err**2).mean())

        def on_epoch(epoch: int, history: TrainingHistory) -> None:
            self._take(params)
            callback(epoch, history)

        rprop = {
            "variant": self.variant,
            "eta_plus": self.eta_plus,
            "eta_minus": self.eta_minus,
            "delta0": self.delta0,
            "delta_max": self.delta_max,
            "delta_min": self.delta_min,
        }
        with torch.no_grad():
            self.history_ = train_full_batch(
                params,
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
                    "kind": KIND,
                },
                callback=None if callback is None else on_epoch,
                progress=self.progress,
                desc="transport model (RPROP)",
            )
        self._take(params)
        return self

    def _rho(self, react_logit: torch.Tensor) -> torch.Tensor:
        """ρ ∈ [0, 1] from its training parameter (zeros without ``reaction``)."""
        if not self.reaction:
            return react_logit.detach() * 0
        return torch.sigmoid(react_logit)

    def _take(self, params: list[torch.Tensor]) -> None:
        """Set the fitted state from the training parameters (detached copies)."""
        self.logits_ = self._logits_of(params[0].detach()).clone()
        self.appearance_ = torch.sigmoid(params[1].detach()).clone()
        self.reaction_ = self._rho(params[2].detach()).clone()

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """Write the model directory (``weights.safetensors`` + ``manifest.json``)."""
        self._check_is_fitted()
        tensors = {
            "active": torch.from_numpy(self.active_.astype(np.uint8)),
            "constant": torch.from_numpy(self.constant_),
            "logits": self.logits_,
            "appearance": self.appearance_,
            "reaction": self.reaction_,
        }
        return save_model_dir(
            path,
            KIND,
            tensors,
            self._hyper(),
            seed=self.seed if isinstance(self.seed, int) else None,
            data_hash=getattr(self, "data_hash_", None),
            extra={"history": self.history_.to_json() if hasattr(self, "history_") else None},
        )

    @classmethod
    def load(cls, path: str | os.PathLike, device: Any = None) -> TransportForwardModel:
        """Read a model directory written by :meth:`save` onto ``device``.

        ``device``: ``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device`` or ``None`` (the
        default device, :func:`~anticipation.device.default_device`).

        Raises:
            ModelFileError: wrong kind, corrupted or mismatched files, non-finite weights, or
                hyperparameters that do not fit the stored shapes.
        """
        tensors, manifest = load_model_dir(path, KIND)
        try:
            hyper = {"padding": "zeros"} | manifest.get("hyperparameters", {})
            model = cls(**hyper)
            model._validate_params()
        except (TypeError, ConfigError) as exc:
            raise ModelFileError(
                f"{Path(path) / 'manifest.json'}: field 'hyperparameters' is invalid ({exc})"
            ) from exc
        for name in ("active", "constant", "logits", "appearance", "reaction"):
            if name not in tensors:
                raise ModelFileError(f"{Path(path) / 'weights.safetensors'}: no tensor {name!r}")
        active = tensors["active"].numpy().astype(bool)
        n_p = int(active.sum())
        expect = {
            "active": (SIZE, SIZE),
            "constant": (SIZE, SIZE),
            "logits": (n_p, model.n_window + 1, N_FEATURES),
            "appearance": (n_p,),
            "reaction": (n_p,),
        }
        for name, shape in expect.items():
            t = tensors[name]
            if tuple(t.shape) != shape:
                raise ModelFileError(
                    f"{Path(path) / 'weights.safetensors'}: tensor {name!r} has shape "
                    f"{tuple(t.shape)}; the hyperparameters and 'active' imply {shape}"
                )
            if t.is_floating_point() and not bool(torch.isfinite(t).all()):
                raise ModelFileError(
                    f"{Path(path) / 'weights.safetensors'}: tensor {name!r} holds NaN or Inf"
                )
        dev = resolve_device(device, where="TransportForwardModel.load")
        model._set_structure(active)
        model.constant_ = tensors["constant"].numpy().astype(np.float32)
        model._constant_flat = torch.from_numpy(model.constant_.ravel().copy())
        model.logits_ = tensors["logits"].to(torch.float32).contiguous()
        model.appearance_ = tensors["appearance"].to(torch.float32).contiguous()
        model.reaction_ = tensors["reaction"].to(torch.float32).contiguous()
        if float(model.reaction_.min()) < 0 or float(model.reaction_.max()) > 1:
            raise ModelFileError(
                f"{Path(path) / 'weights.safetensors'}: tensor 'reaction' holds values outside "
                "[0, 1]; allowed: [0, 1] (the reaction must keep outputs in [0, 1])"
            )
        model.data_hash_ = manifest.get("data_hash")
        hist = manifest.get("extra", {}).get("history")
        if hist:
            model.history_ = TrainingHistory.from_json(hist)
        return model.to(dev)
