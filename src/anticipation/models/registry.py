"""Forward-model kinds: one table from a model directory's ``kind`` to the class that loads it.

Every loader (the CLI's ``judge`` and ``train denoiser --noise-from``, the P1 experiments) goes
through :func:`load_forward_model`, so a model directory of any registered kind works wherever a
forward model is expected. ``anticipation train forward --model NAME`` and ``reproduce``
select kinds by their short names (:data:`FORWARD_MODEL_NAMES`).

To add a forward model: give it ``predict(images [B, 40, 40], commands [B, 2]) -> [B, 40, 40]``
(the :class:`~anticipation.simulate.rollout.ForwardModel` protocol), ``fit(dataset,
checkpoint_dir=..., device=...)``, ``save(path)`` (device-free: tensors saved from the CPU) and
a classmethod ``load(path, device=None)`` that checks its manifest ``kind``; then add it to
:data:`FORWARD_MODELS` and :data:`FORWARD_MODEL_NAMES`.
"""

from __future__ import annotations

import os
from typing import Any

from anticipation.errors import ConfigError, ModelFileError
from anticipation.models.io import manifest_kind
from anticipation.models.pixel_mlp import KIND as PIXEL_KIND
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.transport import KIND as TRANSPORT_KIND
from anticipation.models.transport import TransportForwardModel

FORWARD_MODELS: dict[str, type] = {
    PIXEL_KIND: PixelForwardModel,
    TRANSPORT_KIND: TransportForwardModel,
}
"""Manifest ``kind`` -> forward-model class."""

FORWARD_MODEL_NAMES: dict[str, str] = {"p1": PIXEL_KIND, "transport": TRANSPORT_KIND}
"""Short names (CLI ``--model``, ``reproduce --forward``) -> manifest kinds. ``p1`` is P1's
Eq. 1 per-pixel MLP; ``transport`` the motor-conditioned transport model."""


def forward_model_class(name: str) -> type:
    """The class of a forward model given its short name or manifest kind.

    Raises:
        ConfigError: an unknown name, with the allowed ones.
    """
    kind = FORWARD_MODEL_NAMES.get(name, name)
    if kind not in FORWARD_MODELS:
        raise ConfigError(
            f"unknown forward model {name!r}; allowed: {', '.join(FORWARD_MODEL_NAMES)}"
        )
    return FORWARD_MODELS[kind]


def load_forward_model(path: str | os.PathLike, device: Any = None) -> Any:
    """Load the forward model in directory ``path``, whichever registered kind it is.

    ``device``: where its weights go (``"cpu"``, ``"cuda"``, ``"auto"``, a ``torch.device``;
    ``None``: :func:`~anticipation.device.default_device`); the files are device-free.

    Raises:
        ModelFileError: no manifest, or a ``kind`` that is not a forward model (with the
            allowed kinds); the class's loader checks the rest.
    """
    kind = manifest_kind(path)
    if kind not in FORWARD_MODELS:
        raise ModelFileError(
            f"{os.fspath(path)}/manifest.json: field 'kind' is {kind!r}, not a forward model; "
            f"allowed: {', '.join(sorted(FORWARD_MODELS))}"
        )
    return FORWARD_MODELS[kind].load(path, device=device)
