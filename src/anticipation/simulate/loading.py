"""One loader for an anticipator: a forward-model directory, then optionally a denoiser's.

Every place that simulates from files (the command line's ``--models``, the experiments'
training runs, ``drive``) builds its :class:`~anticipation.simulate.rollout.Anticipator` here,
so that any forward-model kind (the manifest's ``kind``, read by the registry) and the
denoiser's prediction noise are handled one way.
"""

from __future__ import annotations

from pathlib import Path

from anticipation.errors import ConfigError
from anticipation.simulate.rollout import Anticipator


def load_anticipator(
    forward: str | Path,
    denoiser: str | Path | None = None,
    prediction_noise: float | None = None,
    novelty_quantile: float | None = None,
) -> Anticipator:
    """The anticipator of a forward-model directory and an optional denoiser directory.

    Args:
        forward: a forward-model directory of any registered kind (``models.registry``).
        denoiser: a ``PatchDenoiser`` directory, or ``None`` for raw rollouts.
        prediction_noise: s² handed to the denoiser at every step (``None``: the denoiser's
            own, e.g. what ``train denoiser --noise-from`` measured); needs a denoiser.
        novelty_quantile: turn the denoiser's novelty gate on at this quantile
            (``denoise.novelty``; ``None``: the denoiser's own setting); needs a denoiser.

    Raises:
        ModelFileError: a directory is missing, corrupt or of an unknown kind (the loaders'
            messages name the file).
        ConfigError: ``prediction_noise`` outside [0, 1] or given without a denoiser;
            ``novelty_quantile`` off the grid, without a denoiser, or for a denoiser without
            thresholds.
    """
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.models.registry import load_forward_model

    model = load_forward_model(forward)
    den = PatchDenoiser.load(denoiser) if denoiser is not None else None
    if novelty_quantile is not None:
        if den is None:
            raise ConfigError("load_anticipator: novelty_quantile needs a denoiser")
        den.set_novelty_gate(novelty_quantile)
    return Anticipator(model, den, prediction_noise=prediction_noise, source=forward)
