"""The patch denoiser of P1: a mixture of probabilistic PCA per retina tile (P1 §3.4).

- :class:`PatchDenoiser` (``patches``): Algorithm 1's unit choice and the projection of a
  predicted image onto the learned manifold of obstacle patches;
- :class:`MixturePPCA` (``mppca``) and :class:`NeuralGas` (``neural_gas``, its initialisation);
- :func:`forward_prediction_noise`: a forward model's one-step error s² for the denoiser.

Names are imported on first use (:mod:`anticipation._lazy`).
"""

from anticipation._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "PatchDenoiser": "patches",
        "forward_prediction_noise": "patches",
        "patch_prediction_noise": "patches",
        "MixturePPCA": "mppca",
        "NeuralGas": "neural_gas",
    },
)
