"""P1 (Gaussier et al.): perception of distances, dead ends and passages through anticipation.

One public module per figure or table, each registering one experiment on import
(``chains``, ``denoiser_units``, ``fig7``, ``fig10``, ``fig13``, ``fig14``, ``fig15``,
``fig16``, ``onestep``, ``validation``), and ``variants``, which registers every one of them once
more for each forward model beyond Eq. 1. Each experiment's ``run(ctx)`` is
``cfg = XConfig.for_scale(ctx.scale)`` (a frozen :class:`~anticipation.experiments.p1._config.
P1Config`) followed by ``measure(ctx, cfg)``, ``figures(ctx, cfg, measured)`` and
``result(cfg, measured, figures)``. Figure modules never import each other; what they share
lives in private modules:

- ``_pipeline``: the exploration dataset, forward models and denoisers (cached stages);
- ``_judgments`` (training runs and executor tasks), ``_scenes`` (the observed test scenes),
  ``_deadends`` (scoring of dead-end verdicts), ``_distance_fit`` (Fig. 10's line);
- ``_truth`` (the world's images of held commands), ``_ring_rotation`` (how far an image
  turned), ``_fig7_diagnostics``, ``_chain_measures``, ``_ego_motion``;
- ``_drawings`` (P1's picture style, strips, the one GIF writer) and the ``_*_figures`` modules.

Obstacle blobs and the obstacle-level scores are library code (:mod:`anticipation.sensing.
obstacles`). The names below are what the command line uses.
"""

from anticipation.experiments.p1._drawings import annotate, gif_bytes, save_gif
from anticipation.experiments.p1._pipeline import DENOISER_SIZES, FORWARD_RECIPES

__all__ = ["DENOISER_SIZES", "FORWARD_RECIPES", "annotate", "gif_bytes", "save_gif"]
