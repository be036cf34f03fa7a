"""Full-batch resilient propagation (RPROP) with checkpoints (P1 §3.3, P2 §2.5).

P1 trains its per-pixel perceptrons with "2 000 epochs of resilient propagation (Riedmiller and
Braun, 1993)". RPROP adapts one step size Δ per weight from the *sign* of successive gradients
only, so the scale of the loss does not matter. Two variants are implemented here, both with the
published defaults η+ = 1.2, η− = 0.5, Δ0 = 0.1, Δmax = 50, Δmin = 1e-6:

``"rprop+"`` (the default: the algorithm of the paper P1 cites, Riedmiller & Braun 1993):
    for each weight, with the gradient g and the previous gradient g':

    * g·g' > 0: Δ ← min(η+·Δ, Δmax); Δw ← −sign(g)·Δ; w ← w + Δw
    * g·g' < 0: Δ ← max(η−·Δ, Δmin); w ← w − Δw' (weight backtracking); g ← 0
    * g·g' = 0: Δw ← −sign(g)·Δ; w ← w + Δw

``"irprop-"`` (Igel & Hüsken 2000; what ``torch.optim.Rprop`` implements, with ``lr`` = Δ0):
    as above, but without backtracking: on a sign change the step shrinks, g ← 0, and the weight
    does not move.

:class:`Rprop` works on plain tensors and takes gradients as arguments, so that models with
hand-written gradients (the 1 600 per-pixel MLPs) need no autograd. :func:`train_full_batch` is the
epoch loop: checkpoints every ``checkpoint_every`` epochs into a model directory (atomically, via
:mod:`anticipation.models.io`), resumption that ends bit-identical to an uninterrupted run, and
optional early stopping on a held-out loss (the best weights are kept and restored).
Ctrl-C and SIGTERM (``timeout``, a batch scheduler) stop it after the current epoch and its
checkpoint.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from tqdm.auto import tqdm

from anticipation._atomic import sigterm_as_interrupt
from anticipation.errors import ConfigError
from anticipation.models.io import load_model_dir, save_model_dir

RPROP_VARIANTS = ("rprop+", "irprop-")
CHECKPOINT_KIND = "rprop_checkpoint"


class Rprop:
    """Resilient propagation on a list of tensors with externally computed gradients.

    Args:
        params: the tensors to update in place (float32 or float64, any shapes).
        variant: ``"rprop+"`` (Riedmiller & Braun 1993, with weight backtracking) or
            ``"irprop-"`` (torch's ``Rprop``); see the module docstring.
        eta_plus: step growth factor on an unchanged gradient sign (default 1.2).
        eta_minus: step shrink factor on a sign change (default 0.5).
        delta0: initial step size Δ0 (default 0.1).
        delta_max: largest step size (default 50).
        delta_min: smallest step size (default 1e-6).
    """

    def __init__(
        self,
        params: Sequence[torch.Tensor],
        *,
        variant: str = "rprop+",
        eta_plus: float = 1.2,
        eta_minus: float = 0.5,
        delta0: float = 0.1,
        delta_max: float = 50.0,
        delta_min: float = 1e-6,
    ) -> None:
        if variant not in RPROP_VARIANTS:
            raise ConfigError(
                f"The 'variant' parameter of Rprop must be one of {RPROP_VARIANTS}. "
                f"Got {variant!r} instead."
            )
        if not (0.0 < eta_minus < 1.0 < eta_plus):
            raise ConfigError(
                f"Rprop needs 0 < eta_minus < 1 < eta_plus; got eta_minus={eta_minus}, "
                f"eta_plus={eta_plus}"
            )
        if not (0.0 < delta_min <= delta0 <= delta_max):
            raise ConfigError(
                f"Rprop needs 0 < delta_min <= delta0 <= delta_max; got {delta_min}, {delta0}, "
                f"{delta_max}"
            )
        self.params = list(params)
        self.variant = variant
        self.eta_plus = eta_plus
        self.eta_minus = eta_minus
        self.delta_max = delta_max
        self.delta_min = delta_min
        self.delta = [torch.full_like(p, delta0) for p in self.params]
        self.prev_grad = [torch.zeros_like(p) for p in self.params]
        self.prev_update = [torch.zeros_like(p) for p in self.params]

    def step(self, grads: Sequence[torch.Tensor]) -> None:
        """Update every parameter in place from its gradient ``grads[i]`` (same shape)."""
        for p, g, delta, g_prev, upd_prev in zip(
            self.params, grads, self.delta, self.prev_grad, self.prev_update, strict=True
        ):
            prod = g * g_prev
            flipped = prod < 0
            factor = torch.where(prod > 0, self.eta_plus, 1.0).masked_fill_(flipped, self.eta_minus)
            delta.mul_(factor).clamp_(self.delta_min, self.delta_max)
            g_eff = g.masked_fill(flipped, 0.0)
            if self.variant == "irprop-":
                p.addcmul_(g_eff.sign(), delta, value=-1.0)
            else:  # rprop+: backtrack the previous update where the sign flipped
                update = g_eff.sign().mul_(delta).neg_()
                update = torch.where(flipped, upd_prev.neg(), update)
                p.add_(update)
                upd_prev.copy_(update.masked_fill_(flipped, 0.0))
            g_prev.copy_(g_eff)

    def state_tensors(self) -> dict[str, torch.Tensor]:
        """The optimiser state as named tensors (for a checkpoint)."""
        out: dict[str, torch.Tensor] = {}
        for i in range(len(self.params)):
            out[f"rprop.delta.{i}"] = self.delta[i]
            out[f"rprop.prev_grad.{i}"] = self.prev_grad[i]
            out[f"rprop.prev_update.{i}"] = self.prev_update[i]
        return out

    def load_state_tensors(self, tensors: dict[str, torch.Tensor]) -> None:
        """Restore the state written by :meth:`state_tensors`."""
        for i in range(len(self.params)):
            self.delta[i].copy_(tensors[f"rprop.delta.{i}"])
            self.prev_grad[i].copy_(tensors[f"rprop.prev_grad.{i}"])
            self.prev_update[i].copy_(tensors[f"rprop.prev_update.{i}"])


@dataclass
class TrainingHistory:
    """Losses recorded by :func:`train_full_batch`.

    Attributes:
        train_loss: training loss after each epoch's forward pass (before its update), one per
            epoch.
        held_out_epochs: the epochs (1-based) at which the held-out loss was evaluated.
        held_out_loss: the held-out loss at those epochs.
        best_epoch: the epoch whose weights were kept (the last one without early stopping).
        stopped_early: whether patience ran out before ``epochs``.
    """

    train_loss: list[float] = field(default_factory=list)
    held_out_epochs: list[int] = field(default_factory=list)
    held_out_loss: list[float] = field(default_factory=list)
    best_epoch: int = 0
    stopped_early: bool = False

    def to_json(self) -> dict[str, Any]:
        """Return a JSON-able dict."""
        return {
            "train_loss": self.train_loss,
            "held_out_epochs": self.held_out_epochs,
            "held_out_loss": self.held_out_loss,
            "best_epoch": self.best_epoch,
            "stopped_early": self.stopped_early,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> TrainingHistory:
        """Inverse of :meth:`to_json`."""
        return cls(
            train_loss=[float(x) for x in d["train_loss"]],
            held_out_epochs=[int(x) for x in d["held_out_epochs"]],
            held_out_loss=[float(x) for x in d["held_out_loss"]],
            best_epoch=int(d["best_epoch"]),
            stopped_early=bool(d["stopped_early"]),
        )


def train_full_batch(
    params: Sequence[torch.Tensor],
    loss_and_grad: Callable[[], tuple[float, Sequence[torch.Tensor]]],
    *,
    epochs: int,
    rprop: dict[str, Any],
    held_out_loss: Callable[[], float] | None = None,
    eval_every: int = 10,
    patience: int | None = None,
    checkpoint_dir: str | os.PathLike | None = None,
    checkpoint_every: int = 50,
    fingerprint: dict[str, Any] | None = None,
    callback: Callable[[int, TrainingHistory], None] | None = None,
    progress: bool | None = None,
    desc: str = "train",
) -> TrainingHistory:
    """Train ``params`` in place with full-batch RPROP.

    Each epoch calls ``loss_and_grad()`` once (the loss over the whole training set and the
    gradients, one per parameter) and applies one :class:`Rprop` step.

    Args:
        params: tensors updated in place.
        loss_and_grad: returns ``(loss, grads)`` at the current ``params``.
        epochs: number of epochs (P1: 2 000).
        rprop: keyword arguments of :class:`Rprop` (variant, eta_plus, eta_minus, delta0,
            delta_max, delta_min).
        held_out_loss: returns the loss on held-out data; enables early stopping.
        eval_every: evaluate the held-out loss every this many epochs (and after the last one).
        patience: stop when the held-out loss has not improved for this many epochs (``None``:
            never stop early, but still keep the best weights when ``held_out_loss`` is given).
        checkpoint_dir: where to write checkpoints (a model directory of kind
            ``"rprop_checkpoint"``); an existing checkpoint there with the same ``fingerprint``
            is resumed.
        checkpoint_every: epochs between checkpoints (and one after the last epoch).
        fingerprint: JSON-able description of the run (hyperparameters, data hash, seed); a
            checkpoint with a different fingerprint is refused.
        callback: called as ``callback(epoch, history)`` after each epoch (and after the
            checkpoint of that epoch was written); may raise to interrupt training.
        progress: show a tqdm bar (``None``: only on a terminal).
        desc: the bar's label.

    Returns:
        The :class:`TrainingHistory`; ``params`` hold the final (or best held-out) weights.

    Raises:
        ConfigError: a checkpoint in ``checkpoint_dir`` belongs to a different run.
        KeyboardInterrupt: on Ctrl-C or SIGTERM. With ``checkpoint_dir`` the first signal
            lets the epoch finish and be checkpointed first (a second one stops at once), so a
            rerun resumes bit-identically without losing finished epochs; without it SIGTERM
            stops at once like Ctrl-C.
    """
    if epochs < 0:
        raise ConfigError(f"train_full_batch: 'epochs' must be >= 0; got {epochs}")
    params = list(params)
    opt = Rprop(params, **rprop)
    history = TrainingHistory()
    best = [p.clone() for p in params]
    best_loss = float("inf")
    start = 0
    fingerprint = dict(fingerprint or {})
    fingerprint["rprop"] = dict(rprop)
    fingerprint["epochs"] = epochs
    if checkpoint_dir is not None and (Path(checkpoint_dir) / "manifest.json").is_file():
        start, best_loss = _load_checkpoint(checkpoint_dir, params, opt, best, history, fingerprint)

    def _checkpoint(epoch: int) -> None:
        if checkpoint_dir is None:
            return
        tensors = {f"param.{i}": p for i, p in enumerate(params)}
        tensors.update({f"best.{i}": b for i, b in enumerate(best)})
        tensors.update(opt.state_tensors())
        save_model_dir(
            checkpoint_dir,
            CHECKPOINT_KIND,
            tensors,
            fingerprint,
            extra={
                "epoch": epoch,
                "best_loss": None if best_loss == float("inf") else best_loss,
                "history": history.to_json(),
            },
        )

    bar = tqdm(
        total=epochs,
        initial=start,
        desc=desc,
        disable=None if progress is None else not progress,
        leave=False,
    )
    epoch = start
    last = start if history.stopped_early else epochs
    stop = _StopRequest() if checkpoint_dir is not None else None
    try:
        with stop if stop is not None else sigterm_as_interrupt():
            for epoch in range(start + 1, last + 1):
                loss, grads = loss_and_grad()
                history.train_loss.append(float(loss))
                opt.step(grads)
                if held_out_loss is not None and (epoch % eval_every == 0 or epoch == epochs):
                    h = float(held_out_loss())
                    history.held_out_epochs.append(epoch)
                    history.held_out_loss.append(h)
                    if h < best_loss:
                        best_loss = h
                        history.best_epoch = epoch
                        for b, p in zip(best, params, strict=True):
                            b.copy_(p)
                    elif (
                        patience is not None
                        and epoch - history.best_epoch >= patience
                        and epoch < epochs
                    ):
                        history.stopped_early = True
                bar.update(1)
                bar.set_postfix(loss=f"{loss:.4g}")
                saved = epoch % checkpoint_every == 0 or epoch == epochs or history.stopped_early
                if saved:
                    _checkpoint(epoch)
                if callback is not None:
                    callback(epoch, history)
                if stop is not None and stop.signum is not None:
                    if not saved:
                        _checkpoint(epoch)
                    stop.raise_interrupt(epoch, checkpoint_dir)
                if history.stopped_early:
                    break
            if stop is not None and stop.signum is not None:  # came after the last check
                stop.raise_interrupt(epoch, checkpoint_dir)
    finally:
        bar.close()
    if held_out_loss is not None and history.held_out_loss:
        for b, p in zip(best, params, strict=True):
            p.copy_(b)
    else:
        history.best_epoch = epoch
    return history


class _StopRequest:
    """Within the block, SIGINT and SIGTERM ask the epoch loop to stop after a checkpoint.

    The first signal is only recorded (``signum``): the loop finishes the epoch, writes a
    checkpoint of it and raises ``KeyboardInterrupt``, so Ctrl-C, ``timeout`` or a scheduler's
    time limit loses no finished epoch and the resumed run is bit-identical to an uninterrupted
    one. A second signal raises ``KeyboardInterrupt`` at once (the atomic writers still leave
    no partial checkpoint). Outside the main thread, and for a signal that is ignored
    (``nohup``-style launches), nothing is installed; the previous handlers are restored on
    exit.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: object) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt(f"interrupted by signal {signum}")
        self.signum = signum

    def raise_interrupt(self, epoch: int, checkpoint_dir: str | os.PathLike | None) -> None:
        """Raise the deferred ``KeyboardInterrupt`` (the checkpoint of ``epoch`` is written)."""
        raise KeyboardInterrupt(
            f"stopped by signal {self.signum} after epoch {epoch}; the checkpoint in "
            f"{checkpoint_dir} resumes from there"
        )

    def __enter__(self) -> _StopRequest:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, getattr(signal, "SIGTERM", None)):
                if sig is None or signal.getsignal(sig) is signal.SIG_IGN:
                    continue
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, signal.SIG_DFL if previous is None else previous)
        self._previous.clear()


def _load_checkpoint(
    checkpoint_dir: str | os.PathLike,
    params: list[torch.Tensor],
    opt: Rprop,
    best: list[torch.Tensor],
    history: TrainingHistory,
    fingerprint: dict[str, Any],
) -> tuple[int, float]:
    tensors, manifest = load_model_dir(checkpoint_dir, CHECKPOINT_KIND)
    from anticipation.models.io import _jsonable

    if manifest.get("hyperparameters") != _jsonable(fingerprint):
        raise ConfigError(
            f"{Path(checkpoint_dir) / 'manifest.json'}: field 'hyperparameters' describes a "
            "different training run (hyperparameters, data or seed differ); remove the "
            "checkpoint directory or choose another one"
        )
    for i, p in enumerate(params):
        p.copy_(tensors[f"param.{i}"])
        best[i].copy_(tensors[f"best.{i}"])
    opt.load_state_tensors(tensors)
    extra = manifest["extra"]
    restored = TrainingHistory.from_json(extra["history"])
    history.train_loss[:] = restored.train_loss
    history.held_out_epochs[:] = restored.held_out_epochs
    history.held_out_loss[:] = restored.held_out_loss
    history.best_epoch = restored.best_epoch
    history.stopped_early = restored.stopped_early
    best_loss = extra["best_loss"]
    return int(extra["epoch"]), float("inf") if best_loss is None else float(best_loss)
