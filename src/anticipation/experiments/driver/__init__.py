"""The driver above the experiments.

``reproduce`` runs them; ``report`` and ``schema`` write ``report.md``/``report.html`` and
``results.json``.
"""
