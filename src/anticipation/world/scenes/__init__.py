"""The shipped scene files (package data), one sub-directory per paper figure.

``p1-train/`` (P1 Fig. 3), ``p1-distance/`` (P1 Fig. 8), ``p1-deadend/`` (P1 Fig. 11) and
``p2-circle/`` (P2 Fig. 1); load them with :func:`anticipation.world.scene.load_shipped`. The
files are written by :mod:`anticipation.world.scenes._generate`.
"""
