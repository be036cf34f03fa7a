"""Acting on the papers' judgments in a closed loop (issue 16): passing, goals.

``passage`` and ``goal`` are experiments; ``_outputs`` draws their figures.
"""
