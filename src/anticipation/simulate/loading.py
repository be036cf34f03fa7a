"""One loader for an anticipator: a forward-model directory, then optionally a denoiser's.

Every place that simulates from files (the command line's ``--models``, the experiments'
training runs, ``drive``) builds its :class:`~anticipation.simulate.rollout.Anticipator` here,
so that any forward-model kind (the manifest's ``kind``, read by the registry) and the
denoiser's prediction noise are handled one way.
"""

from __future__ import annotations

from pathlib import Path

from anticipation.simulate.rollout import Anticipator


def load_anticipator(
    forward: str | Path,
    denoiser: str | Path | None = None,
    prediction_noise: float | None = None,
) -> Anticipator:
    """The anticipator of a forward-model directory and an optional denoiser directory.

    Args:
        forward: a forward-model directory of any registered kind (``models.registry``).
        denoiser: a ``PatchDenoiser`` directory, or ``None`` for raw rollouts.
        prediction_noise: s² handed to the denoiser at every step (``None``: the denoiser's
            own, e.g. what ``train denoiser --noise-from`` measured); needs a denoiser.

    Raises:
        ModelFileError: a directory is missing, corrupt or of an unknown kind (the loaders'
            messages name the file).
        ConfigError: ``prediction_noise`` outside [0, 1] or given without a denoiser.
    """
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.registry import load_forward_model

    model = load_forward_model(forward)
    den = PatchDenoiser.load(denoiser) if denoiser is not None else None
    return Anticipator(model, den, prediction_noise=prediction_noise, source=forward)
