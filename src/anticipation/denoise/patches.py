"""P1's patch denoiser: one mixture of PPCA per tile location (P1 §3.4, Algorithm 1, Fig. 6).

The 40 × 40 image is covered by a 10 × 10 grid of 4 × 4-pixel tiles; the patch of a tile is the
tile with a 2-pixel border (8 × 8, d = 64; pixels outside the image are 0). For each tile
location k a :class:`~anticipation.denoise.mppca.MixturePPCA` with m_k = N_k // 100 + 1 units and
q components is fitted to that location's training patches, where patches whose pixels are all
below ``blank_threshold`` (0.2) are dropped (N_k counts the rest). Neural Gas initialises all 100
mixtures at once (vectorised over tiles).

Denoising a patch x (Algorithm 1): the unit with the smallest normalised Mahalanobis distance
p_i (line 6, with the log-determinant terms) is chosen and x is projected onto its subspace,
x_D = U_j U_jᵀ (x − c_j) + c_j (line 9; for q = 0 the unit's centre); the tiles' centres are
composed into the image.

**Prediction noise** (``prediction_noise`` = s², default 0: Algorithm 1 exactly as in P1). Line 6
is the negative log-likelihood of x under unit i's PPCA model of *clean* training patches,
N(c_i, U_i Λ_i U_iᵀ + σ_i² I). The patches denoised in a mental simulation are not clean
samples: they are forward-model predictions, clean patch plus prediction error. With that error
taken as white of variance s² per pixel, the patch's distribution under unit i is
N(c_i, U_i (Λ_i + s² I) U_iᵀ + (σ_i² + s²) I), so line 6 with λ → λ + s² and σ² → σ² + s² is
the likelihood of the patch actually observed. Without it, a tight unit (small σ², which the
log-determinant favours) wins even where the patch lies far outside it; in P1 Fig. 7's turn the
bricks then smear into a ring within about 10 steps, and with s² they stay separate blobs
(``experiments/p1/fig7.py``). The projection (line 9) is unchanged.
:func:`patch_prediction_noise` measures s² from a forward model's one-step predictions on
held-out exploration data (the robot's own images and commands).

**Near-blank patches.** A patch whose pixels are all below ``blank_threshold`` is like the
patches dropped from training, which the mixture never saw; its tile is set to the tile's
*background*: the mean centre of the dropped training patches of that location (0, i.e. white,
where there were none). The same holds for a tile location without any training patch.

**Speed.** At fit time the units of every tile are packed (padded to the largest m) so that one
batched matrix multiply per tile, ``x @ [U_1 … U_m | c_1 … c_m]``, yields every unit's
projections y_i and the cross terms x·c_i; with ξᵀξ = xᵀx − 2 xᵀc_i + c_iᵀc_i, line 6 becomes
Σ_j y_ij² (1/λ_ij − 1/σ_i²) + (xᵀx − 2 xᵀc_i)/σ_i² + const_i. :meth:`PatchDenoiser.transform_loop`
is the literal per-tile, per-unit loop of Algorithm 1 (the reference and the benchmark baseline).

**Devices** (issue 17). ``fit(..., device=...)`` runs every tile's EM on a torch device (the
Neural Gas initialisation stays a NumPy computation on the host; on a GPU the 100 mixtures are
fitted together in a few batches, :func:`~anticipation.denoise.mppca_batched.fit_many`, on the
CPU one after the other, the faster there: :func:`_batched_em`), ``load(path, device=...)``
and :meth:`PatchDenoiser.to` put the packed matrices there, and :meth:`PatchDenoiser.transform`
denoises there, returning the images on the device they came from. The fitted mixtures
themselves are NumPy arrays, so the model file is the same whichever device fitted it.

**Novelty gate** (``novelty_quantile``, default ``None``: Algorithm 1 exactly; issue 15). A
non-blank patch whose best unit lies farther (line 6 at s² = 0) than that quantile of the tile's
own training patches is one the mixture cannot explain; its tile is left as predicted instead
of projected. :mod:`~anticipation.denoise.novelty` says why and how the thresholds are made;
``fit`` stores them (``novelty_thresholds_``), :meth:`PatchDenoiser.calibrate_novelty` adds
them to a model fitted before they existed.

**Passing s².** ``transform(images, prediction_noise=s2)`` (and the rollout's
``Anticipator(..., prediction_noise=s2)``) denoises with s² without changing the estimator; the
packed matrices of each s² used are kept, so alternating values costs nothing. The attribute
stays the default for calls that give none.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from tqdm.auto import tqdm

from anticipation._estimator import Estimator, InstanceOf, Interval, Options
from anticipation._seeding import resolve_rng
from anticipation.denoise.mppca import MixturePPCA
from anticipation.denoise.mppca_batched import fit_many
from anticipation.denoise.neural_gas import neural_gas_many
from anticipation.denoise.novelty import NOVELTY_QUANTILES, novelty_thresholds
from anticipation.device import resolve_device
from anticipation.errors import ConfigError, ModelFileError
from anticipation.models import cpu_kernels
from anticipation.models.io import load_model_dir, save_model_dir

SIZE = 40
TILE = 4
BORDER = 2
PATCH = TILE + 2 * BORDER
N_GRID = SIZE // TILE
N_TILES = N_GRID * N_GRID
D = PATCH * PATCH
KIND = "patch_denoiser"
# Index of the tile's 4 × 4 centre inside the flattened 8 × 8 patch.
CENTRE = (
    (np.arange(BORDER, BORDER + TILE)[:, None] * PATCH + np.arange(BORDER, BORDER + TILE)[None])
    .ravel()
    .astype(np.int64)
)


def extract_patches(images: torch.Tensor) -> torch.Tensor:
    """Cut images [B, 40, 40] into the 100 overlapping 8 × 8 patches -> [B, 100, 64].

    Tile k = 10·row + col covers pixels [4·row, 4·row + 4) × [4·col, 4·col + 4); its patch adds
    a 2-pixel border, zero outside the image. Patch pixels are row-major.
    """
    b = images.shape[0]
    padded = torch.nn.functional.pad(images.reshape(b, 1, SIZE, SIZE), (BORDER,) * 4)
    cols = torch.nn.functional.unfold(padded, kernel_size=PATCH, stride=TILE)  # (B, 64, 100)
    return cols.transpose(1, 2)


def compose_tiles(centres: torch.Tensor) -> torch.Tensor:
    """Compose tile centres [B, 100, 16] (row-major 4 × 4) into images [B, 40, 40]."""
    b = centres.shape[0]
    return (
        centres.reshape(b, N_GRID, N_GRID, TILE, TILE).permute(0, 1, 3, 2, 4).reshape(b, SIZE, SIZE)
    )


def patch_prediction_noise(predicted: Any, actual: Any, blank_threshold: float = 0.2) -> float:
    """s² for ``prediction_noise``: the error per pixel of the patches the denoiser would see.

    Args:
        predicted: a forward model's one-step predictions [N, 40, 40].
        actual: the images that followed [N, 40, 40] (the robot's own, held out from training).
        blank_threshold: patches of ``predicted`` whose pixels are all below this are left out
            (the denoiser sets them to background instead of choosing a unit).

    Returns:
        The mean over the remaining patches of their mean squared error per pixel.
    """
    pp, ap = extract_patches(_images(predicted)), extract_patches(_images(actual))
    if pp.shape != ap.shape:
        raise ConfigError(
            f"patch_prediction_noise: predicted {tuple(pp.shape[:1])} and actual "
            f"{tuple(ap.shape[:1])} images differ in number"
        )
    live = pp.amax(dim=2) >= blank_threshold
    if not bool(live.any()):
        raise ConfigError(
            "patch_prediction_noise: every predicted patch is near-blank (below "
            f"{blank_threshold}); nothing to measure"
        )
    return float(((pp - ap) ** 2).mean(dim=2)[live].double().mean())


def forward_prediction_noise(forward: Any, dataset: Any, blank_threshold: float = 0.2) -> float:
    """:func:`patch_prediction_noise` of ``forward``'s one-step predictions of ``dataset``.

    Args:
        forward: a forward model with ``predict(images, commands)`` (a ``PixelForwardModel``).
        dataset: exploration data with ``frames``, ``src``, ``dst`` and ``commands``; use
            intervals the forward model was not trained on.
        blank_threshold: as in :func:`patch_prediction_noise`.
    """
    frames = np.asarray(dataset.frames, dtype=np.float32)
    commands = np.asarray(dataset.commands, dtype=np.float32)
    predicted = forward.predict(frames[dataset.src], commands)
    return patch_prediction_noise(predicted, frames[dataset.dst], blank_threshold)


def _batched_em(device: torch.device) -> bool:
    """Whether :meth:`PatchDenoiser.fit` fits the 100 mixtures as batches (``fit_many``).

    On a GPU: one set of batched kernels per EM step instead of 100 sets of small ones and
    100 host round trips. Not on the CPU, where each tile's EM is already bound by its own
    arithmetic (64 × 64 eigendecompositions, the E-step's products) and the padding to a
    batch's largest tile costs what the saved overhead gains: on the quick scale's data
    (one thread, AVX2, 2026-12-18) 21.9–23.6 → 20.3–20.5 s at q = 0, 24.6 → 23.5 s at q = 5,
    31.4 → 33.8 s at q = 20 (on the sparser synthetic frames of
    ``benchmarks/bench_denoiser_em.py`` batching gains 20–40 %; paper-scale tiles are six
    times larger than the quick ones). Both give the same mixtures to rounding
    (``tests/denoise/test_mppca_batched.py``).
    """
    return device.type != "cpu"


_PACKS_KEPT = 4
"""Packed matrix sets (one per s² and device) a denoiser keeps for :meth:`transform`."""


def _images(x: Any, device: torch.device | None = None) -> torch.Tensor:
    t = torch.as_tensor(x)
    if t.dtype != torch.float32 or (device is not None and t.device != device):
        t = t.to(device=device, dtype=torch.float32)
    if t.ndim == 2:
        t = t.unsqueeze(0)
    if t.ndim != 3 or tuple(t.shape[1:]) != (SIZE, SIZE):
        raise ConfigError(
            "PatchDenoiser: images must have shape [B, 40, 40]; got "
            f"{tuple(torch.as_tensor(x).shape)}"
        )
    return t


def _check_noise(value: Any, where: str) -> float:
    """``value`` as s² in [0, 1], or a :class:`ConfigError` naming ``where``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if isinstance(value, bool) or not (0.0 <= v <= 1.0):
        raise ConfigError(f"{where}: prediction_noise {value!r}; allowed: a float in [0, 1]")
    return v


class PatchDenoiser(Estimator):
    """Tile-wise mixture-of-PPCA denoiser for 40 × 40 retina images (P1 §3.4, Algorithm 1).

    Args:
        n_components: q in [0, 64] (P1: 5; 0 projects onto the nearest centre).
        units_per_patch: m_k = N_k // units_per_patch + 1 (P1: 100).
        max_units: optional cap on m_k (``None``: no cap, P1).
        blank_threshold: patches whose pixels are all below this are dropped from training and
            set to the tile's background when denoised (P1: 0.2).
        prediction_noise: s², the variance per pixel of the error in the patches to be denoised
            (module docstring; 0: P1's Algorithm 1). Used only when denoising.
        novelty_quantile: ``None`` (P1) or one of
            :data:`~anticipation.denoise.novelty.NOVELTY_QUANTILES`: tiles whose best unit is
            farther than this quantile of the training patches stay as predicted (the novelty
            gate, module docstring). Used only when denoising.
        n_iter: EM steps per mixture (P1: 30).
        split: remove-and-split of units with a prior below (q + 2)/N (P1).
        t_max_per_unit: Neural Gas steps per unit (thesis: 3 000).
        reg: floor on the variances.
        chunk: images per batched step in :meth:`transform` (speed only).
        seed: int, NumPy generator or ``None``.
        progress: progress bars (``None``: only on a terminal).

    Attributes:
        mixtures_: list of 100 fitted :class:`MixturePPCA` or ``None`` (no training patch).
        n_train_: (100,) N_k, the training patches kept per tile.
        background_: (100, 16) the value a near-blank tile is set to.
        novelty_thresholds_: (len(NOVELTY_QUANTILES), 100) per-tile quantiles of the training
            patches' best-unit distances (absent in files written before the gate existed).
    """

    _parameter_constraints: ClassVar[dict[str, list]] = {
        "n_components": [Interval(int, 0, D)],
        "units_per_patch": [Interval(int, 1, None)],
        "max_units": [Interval(int, 1, None), InstanceOf((type(None),), allow_none=True)],
        "blank_threshold": [Interval(float, 0, 1)],
        "prediction_noise": [Interval(float, 0, 1)],
        "novelty_quantile": [
            Options(NOVELTY_QUANTILES),
            InstanceOf((type(None),), allow_none=True),
        ],
        "n_iter": [Interval(int, 0, None)],
        "split": [InstanceOf((bool,))],
        "t_max_per_unit": [Interval(float, 0, None, closed="neither")],
        "reg": [Interval(float, 0, None, closed="neither")],
        "chunk": [Interval(int, 1, None)],
        "seed": [Interval(int, 0, None), InstanceOf((np.random.Generator,), allow_none=True)],
        "progress": [InstanceOf((bool,), allow_none=True)],
    }

    def __init__(
        self,
        *,
        n_components: int = 5,
        units_per_patch: int = 100,
        max_units: int | None = None,
        blank_threshold: float = 0.2,
        prediction_noise: float = 0.0,
        novelty_quantile: float | None = None,
        n_iter: int = 30,
        split: bool = True,
        t_max_per_unit: float = 3000.0,
        reg: float = 1e-6,
        chunk: int = 32,
        seed: int | np.random.Generator | None = 0,
        progress: bool | None = None,
    ) -> None:
        self.n_components = n_components
        self.units_per_patch = units_per_patch
        self.max_units = max_units
        self.blank_threshold = blank_threshold
        self.prediction_noise = prediction_noise
        self.novelty_quantile = novelty_quantile
        self.n_iter = n_iter
        self.split = split
        self.t_max_per_unit = t_max_per_unit
        self.reg = reg
        self.chunk = chunk
        self.seed = seed
        self.progress = progress

    # ------------------------------------------------------------------ fitting
    def training_patches(self, images: Any) -> tuple[list[np.ndarray], np.ndarray]:
        """Per-tile training patches (blank ones dropped) and per-tile backgrounds.

        Returns:
            (list of 100 arrays (N_k, 64) float64, background (100, 16) float32).
        """
        patches = extract_patches(_images(images)).numpy().astype(np.float64)
        keep = patches.max(axis=2) >= self.blank_threshold  # (N, 100)
        per_tile, background = [], np.zeros((N_TILES, TILE * TILE), dtype=np.float32)
        for k in range(N_TILES):
            per_tile.append(patches[keep[:, k], k])
            blank = patches[~keep[:, k], k]
            if blank.shape[0]:
                background[k] = blank[:, CENTRE].mean(axis=0)
        return per_tile, background

    def n_units_for(self, n_patches: int) -> int:
        """M = N // units_per_patch + 1 (P1), capped by ``max_units`` and by N; 0 if N = 0."""
        if n_patches == 0:
            return 0
        m = n_patches // self.units_per_patch + 1
        if self.max_units is not None:
            m = min(m, self.max_units)
        return min(m, n_patches)

    def neural_gas_init(self, images: Any) -> list[np.ndarray]:
        """The Neural Gas centres of every tile, a list of 100 arrays (m_k, 64).

        They do not depend on q: pass them to :meth:`fit` as ``means_init`` to fit several q on
        the same initialisation (same images and seed).
        """
        self._validate_params()
        per_tile, _ = self.training_patches(images)
        m = [self.n_units_for(x.shape[0]) for x in per_tile]
        return neural_gas_many(
            per_tile,
            m,
            resolve_rng(self.seed),
            t_max_per_unit=self.t_max_per_unit,
            progress=self.progress,
        )

    def fit(
        self,
        images: Any,
        *,
        means_init: list[np.ndarray] | None = None,
        device: Any = None,
    ) -> PatchDenoiser:
        """Fit the 100 mixtures to training images (N, 40, 40) in [0, 1].

        Args:
            images: the training images (P1: the exploration images).
            means_init: optional per-tile initial centres from :meth:`neural_gas_init` with the
                same images and seed (skips the Neural Gas run).
            device: where the EM runs and the denoiser then denoises (``"cpu"``, ``"cuda"``,
                ``"auto"``, a ``torch.device``; ``None``:
                :func:`~anticipation.device.default_device`).

        Returns:
            ``self``.
        """
        self._validate_params()
        dev = resolve_device(device, where="PatchDenoiser.fit")
        rng = resolve_rng(self.seed)
        per_tile, self.background_ = self.training_patches(images)
        self.n_train_ = np.array([x.shape[0] for x in per_tile], dtype=np.int64)
        m = [self.n_units_for(int(n)) for n in self.n_train_]
        if means_init is None:
            means_init = neural_gas_many(
                per_tile, m, rng, t_max_per_unit=self.t_max_per_unit, progress=self.progress
            )
        elif len(means_init) != N_TILES or any(
            np.shape(c) != (mk, D) for c, mk in zip(means_init, m, strict=True) if mk
        ):
            raise ConfigError(
                "PatchDenoiser.fit: means_init must be 100 arrays (m_k, 64) from neural_gas_init "
                "on the same images"
            )
        q = self.n_components
        self.mixtures_: list[MixturePPCA | None] = [
            MixturePPCA(
                n_units=m[k],
                n_components=q,
                n_iter=self.n_iter,
                split=self.split,
                reg=self.reg,
                seed=rng,
                progress=False,
            )
            if m[k]
            else None
            for k in range(N_TILES)
        ]
        live = [k for k in range(N_TILES) if m[k]]
        with tqdm(
            total=N_TILES,
            initial=N_TILES - len(live),
            desc=f"mixtures of PPCA (q={q})",
            disable=None if self.progress is None else not self.progress,
        ) as bar:
            fit_many(
                [self.mixtures_[k] for k in live],
                [per_tile[k] for k in live],
                [means_init[k] for k in live],
                device=dev,
                on_batch=bar.update,
                batched=_batched_em(dev),
            )
        self._device = dev
        self._pack()
        self.calibrate_novelty(images)
        return self

    def calibrate_novelty(self, images: Any) -> PatchDenoiser:
        """Set ``novelty_thresholds_`` from the training images (N, 40, 40); returns self.

        ``fit`` calls it; call it on a model file written before the gate existed, with the
        images it was fitted on.
        """
        self._check_is_fitted()
        self.novelty_thresholds_ = novelty_thresholds(self, _images(images, self.device))
        self.__dict__.pop("_novelty_rows", None)
        return self

    # ------------------------------------------------------------------ devices
    @property
    def device(self) -> torch.device:
        """The device :meth:`transform` denoises on (the CPU unless fitted or moved elsewhere)."""
        return getattr(self, "_device", torch.device("cpu"))

    def to(self, device: Any) -> PatchDenoiser:
        """Denoise on ``device`` from now on (``"cpu"``, ``"cuda"``, ``"auto"``); returns self.

        Raises:
            ConfigError: an unknown device, or ``cuda`` without a GPU.
        """
        self._device = resolve_device(device, where="PatchDenoiser.to")
        if hasattr(self, "mixtures_"):
            self._pack()
        return self

    # ------------------------------------------------------------------ packing
    def _pack(self) -> None:
        """Pack for the attribute ``prediction_noise`` and keep it as the current matrices.

        Sets ``_mats``, ``_off``, ... (what :meth:`_transform_chunk` reads by default) and
        starts a fresh cache of packs (the mixtures may have changed).
        """
        noise = float(self.prediction_noise)
        pack = self._build_pack(noise, self.device)
        self._packs = {(noise, str(self.device)): pack}
        self._packed_noise = noise
        for name, value in pack.items():
            setattr(self, "_" + name, value)

    def _pack_for(self, noise: float) -> dict[str, Any]:
        """The packed matrices for s² = ``noise`` on the current device (cached)."""
        packs = self.__dict__.setdefault("_packs", {})
        key = (float(noise), str(self.device))
        if key not in packs:
            if len(packs) >= _PACKS_KEPT:
                del packs[next(iter(packs))]
            packs[key] = self._build_pack(float(noise), self.device)
        return packs[key]

    def _build_pack(self, noise: float, device: torch.device) -> dict[str, Any]:
        """The padded per-tile matrices used by :meth:`transform` (float32), on ``device``."""
        q = self.n_components
        m_max = max([mx.n_units for mx in self.mixtures_ if mx is not None] or [1])
        mats = torch.zeros(N_TILES, D, m_max * (q + 1))
        off = torch.zeros(N_TILES, m_max, q)
        w = torch.zeros(N_TILES, m_max, q)
        scales = torch.ones(N_TILES, m_max, q)
        inv_s2 = torch.zeros(N_TILES, m_max)
        const = torch.full((N_TILES, m_max), float("inf"))
        cen_c = torch.zeros(N_TILES, m_max, TILE * TILE)
        cen_u = torch.zeros(N_TILES, m_max, TILE * TILE, q)
        for k, mx in enumerate(self.mixtures_):
            if mx is None:
                continue
            mk = mx.n_units
            c = torch.from_numpy(mx.means_)
            u = torch.from_numpy(mx.components_)
            lam = torch.from_numpy(mx.explained_variance_) + noise
            s2 = torch.from_numpy(mx.noise_variance_) + noise
            full = q == D
            i_s2 = torch.zeros_like(s2) if full else 1.0 / s2
            wk = 1.0 / lam - i_s2[:, None]
            # Scale each component by sqrt|w| so that Σ_q w_q y_q² = sign · ‖y'‖² (one norm).
            scale = wk.abs().clamp_min(1e-12).sqrt()
            mats[k, :, : mk * q] = (u * scale[:, None, :]).permute(1, 0, 2).reshape(D, mk * q)
            mats[k, :, m_max * q : m_max * q + mk] = c.T.float()
            off[k, :mk] = (torch.einsum("md,mdq->mq", c, u) * scale).float()
            w[k, :mk] = wk.float()
            scales[k, :mk] = scale.float()
            inv_s2[k, :mk] = i_s2.float()
            logdet = torch.log(lam).sum(-1) + (0.0 if full else (D - q) * torch.log(s2))
            const[k, :mk] = ((c * c).sum(-1) * i_s2 + logdet).float()
            cen_c[k, :mk] = c[:, CENTRE].float()
            cen_u[k, :mk] = u[:, CENTRE, :].float()
        # Σ_q w_q y_q² = sign · ‖scaled y‖² when every w has one sign: w = 1/λ − 1/σ² ≤ 0 for
        # q < d (λ ≥ σ², the mean of the discarded eigenvalues); w = 1/λ > 0 for q = d.
        live = w[scales > 0] if q else w.reshape(-1)
        w_sign = -1.0 if bool((live <= 0).all()) else 1.0 if bool((live >= 0).all()) else 0.0
        pack: dict[str, Any] = {
            "mats": mats,
            "off": off,
            "w": w,
            "inv_s2": inv_s2,
            "scale": scales,
            "const": const,
            "cen_c": cen_c,
            "cen_u": cen_u,
            "has_mix": torch.tensor([mx is not None for mx in self.mixtures_]),
            "bg": torch.from_numpy(np.asarray(self.background_, dtype=np.float32)),
        }
        pack = {k: v.to(device) for k, v in pack.items()}
        pack["tiles"] = torch.arange(N_TILES, device=device)[:, None]
        pack["w_sign"] = w_sign
        pack["noise"] = noise
        pack["m_max"] = m_max
        return pack

    # ------------------------------------------------------------------ denoising
    def _distances(self, p: torch.Tensor, pk: dict[str, Any]) -> tuple[torch.Tensor, ...]:
        """Line 6's p_i of every unit for patches p (100, B, 64) under pack ``pk``.

        Returns:
            ``(dist, y, xc, xx)``: dist (100, B, m) (``inf`` for padding units), the scaled
            projections y (100, B, m, q) (sqrt|w|·y, what the projection rescales), the cross
            terms x·c_i (100, B, m) and xᵀx (100, B, 1).
        """
        b = p.shape[1]
        q, m_max = self.n_components, pk["m_max"]
        z = torch.bmm(p, pk["mats"])  # (100, B, m(q+1))
        y = z[:, :, : m_max * q].view(N_TILES, b, m_max, q).sub_(pk["off"][:, None])  # sqrt|w|·y
        xc = z[:, :, m_max * q :]  # (100, B, m)
        xx = (p * p).sum(-1, keepdim=True)  # (100, B, 1)
        dist = (xx - 2.0 * xc) * pk["inv_s2"][:, None] + pk["const"][:, None]
        if q and pk["w_sign"]:
            dist.add_(torch.linalg.vector_norm(y, dim=-1).square_(), alpha=pk["w_sign"])
        elif q:
            dist.add_((y * y * (pk["w"] / pk["scale"].square())[:, None]).sum(-1))
        return dist, y, xc, xx

    def _clean_distance(
        self, y: torch.Tensor, xc: torch.Tensor, xx: torch.Tensor, pk: dict
    ) -> torch.Tensor:
        """Line 6 at s² = 0 (the gate's question) from :meth:`_distances` under pack ``pk``.

        The projections and cross terms do not depend on s², only their weights do, so no
        second matrix multiply is needed: Σ_q w_q(0) y_q² with y = (scaled y) / sqrt|w(s²)|.
        """
        p0 = self._pack_for(0.0)
        dist = (xx - 2.0 * xc) * p0["inv_s2"][:, None] + p0["const"][:, None]
        if self.n_components:
            dist.add_((y * y * (p0["w"] / pk["scale"].square())[:, None]).sum(-1))
        return dist

    @torch.no_grad()
    def best_unit_distance(self, images: Any) -> tuple[torch.Tensor, torch.Tensor]:
        """The best unit's line-6 distance at s² = 0 per image and tile, and the blank tiles.

        Args:
            images: [B, 40, 40], computed on :attr:`device`.

        Returns:
            ``(dist, blank)``, both [B, 100] on :attr:`device`: the smallest p_i of the tile's
            units (``inf`` where the tile has no mixture) and whether the patch is near-blank.
        """
        self._check_is_fitted()
        x = _images(images, self.device)
        p = extract_patches(x).transpose(0, 1).contiguous()
        dist = self._distances(p, self._pack_for(0.0))[0]
        blank = p.amax(dim=2) < self.blank_threshold
        return dist.amin(dim=2).T, blank.T

    def set_novelty_gate(self, quantile: float | None) -> PatchDenoiser:
        """Turn the novelty gate on at ``quantile`` (``None``: off, Algorithm 1); returns self.

        Raises:
            ConfigError: a quantile not in ``NOVELTY_QUANTILES``, or a model without
                ``novelty_thresholds_`` (call :meth:`calibrate_novelty`).
        """
        self.novelty_quantile = quantile
        self._novelty_row()
        return self

    def _novelty_row(self) -> torch.Tensor | None:
        """The per-tile thresholds (100,) of ``novelty_quantile`` on the device, or ``None``."""
        quantile = self.novelty_quantile
        if quantile is None:
            return None
        if quantile not in NOVELTY_QUANTILES:
            self._validate_params()  # raises, naming the allowed values
        if getattr(self, "novelty_thresholds_", None) is None:
            raise ConfigError(
                "PatchDenoiser: novelty_quantile is set but this denoiser has no "
                "novelty_thresholds_ (fitted before the gate existed): call "
                "calibrate_novelty(training images) first"
            )
        rows = self.__dict__.setdefault("_novelty_rows", {})
        key = (float(quantile), str(self.device))
        if key not in rows:
            g = NOVELTY_QUANTILES.index(quantile)
            rows[key] = torch.from_numpy(self.novelty_thresholds_[g]).to(self.device)
        return rows[key]

    def _transform_chunk(self, x: torch.Tensor, pk: dict[str, Any]) -> torch.Tensor:
        b = x.shape[0]
        q = self.n_components
        p = extract_patches(x).transpose(0, 1).contiguous()  # (100, B, 64)
        dist, y, xc, xx = self._distances(p, pk)
        j = dist.argmin(dim=2)  # (100, B)
        tiles = pk["tiles"]
        out = pk["cen_c"][tiles, j]  # (100, B, 16)
        if q:
            batch = torch.arange(b, device=x.device)[None, :]
            yj = y[tiles, batch, j] / pk["scale"][tiles, j]  # (100, B, q)
            out = out + torch.einsum("kbpq,kbq->kbp", pk["cen_u"][tiles, j], yj)
        blank = (p.amax(dim=2) < self.blank_threshold) | ~pk["has_mix"][:, None]
        threshold = self._novelty_row()
        if threshold is not None:  # the novelty gate: unexplained tiles stay as predicted
            clean = dist if pk["noise"] == 0.0 else self._clean_distance(y, xc, xx, pk)
            novel = (clean.amin(dim=2) > threshold[:, None]) & ~blank
            out = torch.where(novel[:, :, None], p[:, :, CENTRE], out)
        out = torch.where(blank[:, :, None], pk["bg"][:, None, :], out)
        return compose_tiles(out.transpose(0, 1))

    def _fused_arrays(self, pk: dict[str, Any]) -> dict[str, Any]:
        """Pack ``pk`` as the NumPy arrays of the fused kernel, with the gate's (cached).

        Cached in ``pk`` per gate threshold row (a new row, from another quantile or a new
        calibration, is a new object; the cache holds it, so its ``id`` is not reused).
        """
        threshold = self._novelty_row()
        key = ("fused", None if threshold is None else id(threshold))
        if key not in pk:
            arr = {n: pk[n].numpy() for n in ("off", "inv_s2", "const", "scale")}
            arr["mats_t"] = pk["mats"].transpose(1, 2).contiguous().numpy()
            arr.update({n: pk[n].numpy() for n in ("cen_c", "cen_u", "has_mix", "bg")})
            scale2 = pk["scale"].square()
            arr["wq"] = (pk["w"] / scale2).numpy()
            arr["w_sign"] = pk["w_sign"]
            gate = None
            if threshold is not None:
                p0 = self._pack_for(0.0)
                gate = {"threshold": threshold.numpy()}
                gate.update(inv_s2=p0["inv_s2"].numpy(), const=p0["const"].numpy())
                gate["wq"] = (p0["w"] / scale2).numpy()
            pk[key] = (arr, gate, threshold)
        return pk[key][:2]

    def _transform_fused(self, x: torch.Tensor, pk: dict[str, Any]) -> torch.Tensor:
        """:meth:`_transform_chunk` for a few CPU images in one fused kernel (issue 17)."""
        arr, gate = self._fused_arrays(pk)
        images = np.ascontiguousarray(x.numpy(), dtype=np.float32)
        return torch.from_numpy(cpu_kernels.denoise_images(images, arr, self.blank_threshold, gate))

    @torch.no_grad()
    def transform(self, images: Any, prediction_noise: float | None = None) -> torch.Tensor:
        """Denoise images [B, 40, 40] (torch or NumPy) -> float32 tensor [B, 40, 40].

        Args:
            images: the images; the result is on their device (NumPy: the CPU), computed on
                :attr:`device`.
            prediction_noise: s² for this call (module docstring); ``None`` uses the attribute
                ``prediction_noise``. The estimator is not changed.

        Raises:
            ConfigError: ``prediction_noise`` outside [0, 1].
        """
        self._check_is_fitted()
        if prediction_noise is None:
            if getattr(self, "_packed_noise", None) != float(self.prediction_noise):
                self._validate_params()  # the attribute changed since the last packing
            noise = float(self.prediction_noise)
        else:
            noise = _check_noise(prediction_noise, "PatchDenoiser.transform")
        pk = self._pack_for(noise)
        back = images.device if isinstance(images, torch.Tensor) else torch.device("cpu")
        x = _images(images, self.device)
        if cpu_kernels.use_fused(self.device, x.shape[0]):
            return self._transform_fused(x, pk).to(back)
        out = (
            torch.cat(
                [
                    self._transform_chunk(x[i : i + self.chunk], pk)
                    for i in range(0, x.shape[0], self.chunk)
                ]
            )
            if x.shape[0]
            else x.clone()
        )
        return out.to(back)

    @torch.no_grad()
    def transform_loop(self, image: Any, prediction_noise: float | None = None) -> torch.Tensor:
        """Reference: Algorithm 1 literally, a loop over tiles and units (float64) -> [40, 40].

        ``prediction_noise`` as in :meth:`transform`. Runs on the CPU.
        """
        self._check_is_fitted()
        noise = (
            float(self.prediction_noise)
            if prediction_noise is None
            else _check_noise(prediction_noise, "PatchDenoiser.transform_loop")
        )
        x = _images(image, torch.device("cpu"))[:1]
        patches = extract_patches(x)[0].double()
        threshold = self._novelty_row()
        out = torch.zeros(N_TILES, TILE * TILE, dtype=torch.float64)
        for k in range(N_TILES):
            xk = patches[k]
            mx = self.mixtures_[k]
            if mx is None or float(xk.max()) < self.blank_threshold:
                out[k] = torch.from_numpy(self.background_[k]).double()
                continue
            best_p, (u, y, i) = self._best_unit_loop(xk, mx, noise)
            if threshold is not None:  # the novelty gate, line 6 at s² = 0
                clean_p = best_p if noise == 0.0 else self._best_unit_loop(xk, mx, 0.0)[0]
                if clean_p > float(threshold[k]):
                    out[k] = xk[torch.from_numpy(CENTRE)]
                    continue
            xd = u @ y + torch.from_numpy(mx.means_[i])
            out[k] = xd[torch.from_numpy(CENTRE)]
        return compose_tiles(out[None]).float()[0]

    def _best_unit_loop(self, xk: torch.Tensor, mx: MixturePPCA, noise: float) -> tuple[float, Any]:
        """Algorithm 1 line 6 unit by unit: (smallest p_i, (U_j, y_j, j)) for one patch."""
        q = self.n_components
        best, best_p = None, float("inf")
        for i in range(mx.n_units):
            xi = xk - torch.from_numpy(mx.means_[i])
            u = torch.from_numpy(mx.components_[i])
            y = u.T @ xi
            lam = torch.from_numpy(mx.explained_variance_[i]) + noise
            s2 = float(mx.noise_variance_[i]) + noise
            pi = float((y * y / lam).sum()) + float(torch.log(lam).sum())
            if q < D:
                pi += float(xi @ xi - y @ y) / s2 + (D - q) * np.log(s2)
            if pi < best_p:
                best, best_p = (u, y, i), pi
        return best_p, best

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """Write the model directory (every tile's mixture in one safetensors file)."""
        self._check_is_fitted()
        tensors: dict[str, Any] = {
            "background": self.background_.astype(np.float32),
            "n_train": self.n_train_,
        }
        if getattr(self, "novelty_thresholds_", None) is not None:
            tensors["novelty_thresholds"] = self.novelty_thresholds_.astype(np.float32)
        units = []
        for k, mx in enumerate(self.mixtures_):
            units.append(0 if mx is None else mx.n_units)
            if mx is None:
                continue
            tensors[f"tile{k}.means"] = mx.means_
            tensors[f"tile{k}.weights"] = mx.weights_
            tensors[f"tile{k}.components"] = mx.components_
            tensors[f"tile{k}.explained_variance"] = mx.explained_variance_
            tensors[f"tile{k}.noise_variance"] = mx.noise_variance_
        hyper = self.get_params()
        if not isinstance(hyper["seed"], int):
            hyper["seed"] = None
        return save_model_dir(
            path,
            KIND,
            tensors,
            hyper,
            seed=hyper["seed"],
            extra={"units": units},
        )

    @classmethod
    def load(cls, path: str | os.PathLike, device: Any = None) -> PatchDenoiser:
        """Read a model directory written by :meth:`save`; it denoises on ``device``.

        ``device``: ``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device`` or ``None`` (the
        default device, :func:`~anticipation.device.default_device`).

        Raises:
            ModelFileError: wrong kind, corrupted files, or tensors that disagree with the
                manifest's hyperparameters.
        """
        tensors, manifest = load_model_dir(path, KIND)
        where = Path(path) / "manifest.json"
        try:
            den = cls(**manifest.get("hyperparameters", {}))
            den._validate_params()
        except (TypeError, ConfigError) as exc:
            raise ModelFileError(f"{where}: field 'hyperparameters' is invalid ({exc})") from exc
        units = manifest.get("extra", {}).get("units")
        if not isinstance(units, list) or len(units) != N_TILES:
            raise ModelFileError(f"{where}: field 'extra.units' must list 100 unit counts")
        q = den.n_components
        den.background_ = tensors["background"].numpy().astype(np.float32)
        den.n_train_ = tensors["n_train"].numpy().astype(np.int64)
        if "novelty_thresholds" in tensors:  # absent in files from before the novelty gate
            thr = tensors["novelty_thresholds"]
            if tuple(thr.shape) != (len(NOVELTY_QUANTILES), N_TILES):
                raise ModelFileError(
                    f"{Path(path) / 'weights.safetensors'}: tensor 'novelty_thresholds' must be "
                    f"of shape ({len(NOVELTY_QUANTILES)}, {N_TILES}), got {tuple(thr.shape)}"
                )
            den.novelty_thresholds_ = thr.numpy().astype(np.float32)
        den.mixtures_ = []
        for k, mk in enumerate(units):
            if not mk:
                den.mixtures_.append(None)
                continue
            shapes = {
                "means": (mk, D),
                "weights": (mk,),
                "components": (mk, D, q),
                "explained_variance": (mk, q),
                "noise_variance": (mk,),
            }
            mx = MixturePPCA(n_units=int(mk), n_components=q, n_iter=den.n_iter, seed=None)
            for name, shape in shapes.items():
                key = f"tile{k}.{name}"
                if key not in tensors or tuple(tensors[key].shape) != shape:
                    raise ModelFileError(
                        f"{Path(path) / 'weights.safetensors'}: tensor {key!r} missing or not of "
                        f"shape {shape}"
                    )
                setattr(mx, name + "_", tensors[key].numpy().astype(np.float64))
            mx.n_features_in_ = D
            den.mixtures_.append(mx)
        den._device = resolve_device(device, where="PatchDenoiser.load")
        den._pack()
        return den
