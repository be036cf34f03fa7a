"""P2: perception of the centre of a circle and goal-directed motor sequences by anticipation.

One module per figure or table; ``_pipeline`` builds the sector data, models and plans they share.
"""
