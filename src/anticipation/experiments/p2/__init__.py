"""P2: perception of the centre of a circle and goal-directed motor sequences by anticipation.

One public module per figure or table (``fig4``, ``fig9`` … ``fig13``, ``table1``) and
``validation`` (Table 1's protocol on validation circles, where P2's choices are made), each
registering itself on import (``experiments.all_experiments`` finds them); the private modules
hold what they share: ``_config`` (the sizes per scale, :class:`P2Config`), ``_circle`` (the
circle scene, P2's camera, the too-close distances), ``_pipeline`` (the datasets, the sector
model, the chain's errors, and the names above in one namespace), and Table 1's goal runs,
rows and outputs (``_goal_runs``, ``_table1_rows``, ``_table1_outputs``).

The names below are what the command line needs (``train``'s recipes, ``train sector``,
``plan goal``, ``drive``).
"""

from anticipation.experiments.p2._circle import too_close_px
from anticipation.experiments.p2._config import SIZES, P2Config
from anticipation.experiments.p2._pipeline import pyplot, seen_patterns

__all__ = ["SIZES", "P2Config", "pyplot", "seen_patterns", "too_close_px"]
