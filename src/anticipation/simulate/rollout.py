"""Mental simulation: a chain of (forward model ∘ denoiser), batched (P1 §2, Fig. 2).

One *anticipation step* maps images [B, 40, 40] and wheel commands [B, 2] (mm/s) to the
predicted next images: the forward model predicts, then the denoiser (if any) cleans the
prediction. :class:`Anticipator` counts every image predicted in ``n_steps`` (P1 reports the
number of prediction steps a judgment needed: one image predicted once is one step, so a batch
of B images advanced once counts B steps).

**Devices** (issue 17). The anticipator computes where its forward model's weights are
(:func:`anticipation.device.device_of`): the images and commands are moved there once, a
rollout stays there for all its steps (no host round trip between steps), and the result comes
back on the device of the images given (NumPy: the CPU).

**Finite images only** (issue 20). A forward model whose weights are finite but huge (e.g.
±3e38, which loads: only NaN/Inf weights are refused) overflows and imagines NaN or Inf pixels,
which the plans would read as free space or obstacles and judge from. Every step's images are
checked with one ``isfinite`` per step (:meth:`Anticipator.step`) or per rollout
(:meth:`Anticipator.rollout`, on the device, so the steps stay free of host round trips), and
non-finite ones raise a :class:`~anticipation.errors.ModelFileError` naming the model
directory (``source``).

Example::

    sim = Anticipator(PixelForwardModel.load("models/forward"), PatchDenoiser.load("models/den"))
    frames = sim.rollout(image, [(25, -25)] * 20)   # [1, 21, 40, 40], frames[:, 0] = image
"""

from __future__ import annotations

import os
from typing import Any, Protocol

import numpy as np
import torch

from anticipation.device import device_of
from anticipation.errors import ConfigError, ModelFileError


class ForwardModel(Protocol):
    """What :class:`Anticipator` needs of a forward model."""

    def predict(self, images: Any, commands: Any) -> torch.Tensor:
        """Images [B, 40, 40], commands [B, 2] mm/s -> next images [B, 40, 40]."""
        ...


class Denoiser(Protocol):
    """What :class:`Anticipator` needs of a denoiser."""

    def transform(self, images: Any) -> torch.Tensor:
        """Images [B, 40, 40] -> denoised images [B, 40, 40].

        A denoiser that takes ``prediction_noise`` (s², :class:`~anticipation.denoise.patches.
        PatchDenoiser`) gets it from :class:`Anticipator` when one is set there.
        """
        ...


def _images(x: Any) -> torch.Tensor:
    t = torch.as_tensor(x)
    if t.dtype != torch.float32:
        t = t.to(torch.float32)
    if t.ndim == 2:
        t = t.unsqueeze(0)
    if t.ndim != 3:
        raise ConfigError(f"Anticipator: images must be [B, H, W]; got {tuple(t.shape)}")
    return t


def _commands(commands: Any, device: torch.device) -> torch.Tensor:
    """Commands as float32 on ``device`` (a tensor is moved, anything else read by NumPy)."""
    if isinstance(commands, torch.Tensor):
        return commands.detach().to(device=device, dtype=torch.float32)
    return torch.as_tensor(np.asarray(commands, dtype=np.float32)).to(device)


Status = int | torch.Tensor
"""A step's finiteness flag (:meth:`Anticipator._advance`): an int on the CPU, else a 0-d tensor."""


def _nonfinite(t: torch.Tensor) -> bool | torch.Tensor:
    """Whether ``t`` holds NaN or Inf: a bool on the CPU, a 0-d bool tensor elsewhere.

    On the CPU the test runs through NumPy (about 10 µs for a few images against torch's
    50 µs per ``isfinite().all()``: it is taken three times per anticipation step); on an
    accelerator it stays a device tensor, so that a rollout never waits for the host.
    """
    if t.device.type == "cpu":
        return not bool(np.isfinite(t.detach().numpy()).all())
    return ~torch.isfinite(t).all()


def _worse(a: Status, b: Status) -> Status:
    """The larger of two finiteness flags, staying on the device when either is a tensor."""
    if isinstance(a, int) and isinstance(b, int):
        return max(a, b)
    dev = a.device if isinstance(a, torch.Tensor) else b.device
    return torch.maximum(
        torch.as_tensor(a, dtype=torch.uint8, device=dev),
        torch.as_tensor(b, dtype=torch.uint8, device=dev),
    )


class Anticipator:
    """A chain of forward model and denoiser over a batch of hypothetical futures.

    Args:
        forward: a fitted forward model with ``predict(images [B,40,40], commands [B,2])``
            (e.g. :class:`~anticipation.models.pixel_mlp.PixelForwardModel`).
        denoiser: a fitted denoiser with ``transform(images)`` (e.g.
            :class:`~anticipation.denoise.patches.PatchDenoiser`), or ``None`` for raw rollouts.
        prediction_noise: s² passed to ``denoiser.transform(images, prediction_noise=s²)``
            (``None``: the denoiser's own default, its ``prediction_noise`` attribute).
        source: the forward model's directory (or any name), for messages: non-finite images
            raise a :class:`~anticipation.errors.ModelFileError` that starts with it
            (:func:`~anticipation.simulate.loading.load_anticipator` sets it).

    Attributes:
        n_steps: images predicted so far (each image of a batch advanced once counts one);
            reset with :meth:`reset_count`.
    """

    def __init__(
        self,
        forward: ForwardModel,
        denoiser: Denoiser | None = None,
        prediction_noise: float | None = None,
        source: str | os.PathLike | None = None,
    ) -> None:
        if prediction_noise is not None:
            v = float(prediction_noise)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(
                    f"Anticipator: prediction_noise {prediction_noise!r}; allowed: a float in "
                    "[0, 1] or None"
                )
            if denoiser is None:
                raise ConfigError(
                    "Anticipator: prediction_noise is given but there is no denoiser; give a "
                    "denoiser or leave prediction_noise as None"
                )
        self.forward = forward
        self.denoiser = denoiser
        self.prediction_noise = prediction_noise
        self.source = None if source is None else str(source)
        self.n_steps = 0

    @property
    def device(self) -> torch.device:
        """The device the chain computes on: the forward model's (the CPU if it has none)."""
        return device_of(self.forward)

    def _advance(self, x: torch.Tensor, c: torch.Tensor) -> tuple[torch.Tensor, Status]:
        """Forward model, then denoiser, on tensors already on :attr:`device`.

        Returns the images and a flag: 0 all finite, 1 the forward model's prediction is not,
        2 only the denoiser's output is not. Over a rollout the largest flag names the part
        that first turned finite images into non-finite ones (once an image is NaN, every later
        prediction from it is: flag 1 after flag 2). The flag is a 0-d tensor on an
        accelerator (no synchronisation) and a Python int on the CPU (see :func:`_nonfinite`).
        """
        y = self.forward.predict(x, c)
        forward_bad = _nonfinite(y)
        if self.denoiser is not None:
            if self.prediction_noise is None:
                y = self.denoiser.transform(y)
            else:
                y = self.denoiser.transform(y, prediction_noise=self.prediction_noise)
        status: Status
        if isinstance(forward_bad, bool):  # the CPU: plain ints, no tensor arithmetic
            status = 1 if forward_bad else 0
            if not forward_bad and self.denoiser is not None and _nonfinite(y):
                status = 2
        else:
            status = forward_bad.to(torch.uint8)
            if self.denoiser is not None:
                status = status + 2 * (_nonfinite(y) & ~forward_bad).to(torch.uint8)
        self.n_steps += x.shape[0]
        return y, status

    def _refuse(self, status: Status) -> None:
        """Raise if ``status`` (from :meth:`_advance`, worst over the steps) is not 0."""
        code = int(status)
        if code == 0:
            return
        where = self.source or f"Anticipator ({type(self.forward).__name__})"
        culprit = "forward model" if code == 1 else "denoiser used with this forward model"
        raise ModelFileError(
            f"{where}: the {culprit} produced non-finite images (NaN or Inf pixels) from finite "
            "ones in the mental simulation; its weights are finite but so large that the "
            "arithmetic overflows, so no judgment can be made with it: retrain the model or use "
            "another one"
        )

    @staticmethod
    def _check_start(x: torch.Tensor, where: str) -> None:
        if bool(_nonfinite(x)):
            raise ConfigError(
                f"Anticipator.{where}: the images given hold NaN or Inf; allowed: finite images"
            )

    def reset_count(self) -> None:
        """Set :attr:`n_steps` back to 0."""
        self.n_steps = 0

    @torch.no_grad()
    def step(self, images: Any, commands: Any) -> torch.Tensor:
        """One anticipation step for every image of the batch.

        Args:
            images: [B, 40, 40] (or [40, 40]) current (imagined) images.
            commands: [B, 2] (or [2], applied to all) wheel speeds (v_L, v_R) in mm/s.

        Returns:
            float32 tensor [B, 40, 40]: forward prediction, denoised if a denoiser is set, on
            the device of ``images`` (NumPy: the CPU).

        Raises:
            ModelFileError: the forward model or the denoiser produced NaN or Inf pixels.
            ConfigError: ``images`` hold NaN or Inf, or the shapes do not fit.
        """
        x = _images(images)
        back, dev = x.device, self.device
        c = _commands(commands, dev)
        if c.ndim == 1:
            c = c.expand(x.shape[0], 2)
        if c.shape != (x.shape[0], 2):
            raise ConfigError(
                f"Anticipator.step: commands must be [B, 2] with B = {x.shape[0]}; got "
                f"{tuple(c.shape)}"
            )
        x = x.to(dev)
        self._check_start(x, "step")
        y, status = self._advance(x, c)
        self._refuse(status)  # one synchronisation per step
        return y.to(back)

    @torch.no_grad()
    def rollout(self, image: Any, commands: Any, keep: bool = True) -> torch.Tensor:
        """Simulate a movement plan from a start image.

        Args:
            image: start image [40, 40] or a batch [B, 40, 40].
            commands: (T, 2) commands shared by every batch element, or (B, T, 2).
            keep: return every image (otherwise only the start and the last).

        Returns:
            float32 tensor [B, T + 1, 40, 40] (``keep``) or [B, 2, 40, 40]; index 0 is the start;
            on the device of ``image`` (NumPy: the CPU).

        Raises:
            ModelFileError: the forward model or the denoiser produced NaN or Inf pixels in
                any step (checked once, after the last).
            ConfigError: ``image`` holds NaN or Inf, or the shapes do not fit.
        """
        x = _images(image)
        back, dev = x.device, self.device
        c = _commands(commands, dev)
        if c.ndim == 2:
            c = c.unsqueeze(0).expand(x.shape[0], -1, -1)
        if c.ndim != 3 or c.shape[2] != 2:
            raise ConfigError(
                f"Anticipator.rollout: commands must be (T, 2) or (B, T, 2); got {tuple(c.shape)}"
            )
        if x.shape[0] == 1 and c.shape[0] > 1:
            x = x.expand(c.shape[0], -1, -1)
        if c.shape[0] != x.shape[0]:
            raise ConfigError(
                f"Anticipator.rollout: {x.shape[0]} start images but commands for {c.shape[0]}"
            )
        cur = x.to(dev)
        self._check_start(cur, "rollout")
        frames = [cur.clone()]
        worst: Status = 0
        for t in range(c.shape[1]):
            cur, status = self._advance(cur, c[:, t])
            worst = _worse(worst, status)
            if keep:
                frames.append(cur)
        if not keep:
            frames.append(cur)
        self._refuse(worst)  # one synchronisation per rollout
        return torch.stack(frames, dim=1).to(back)
