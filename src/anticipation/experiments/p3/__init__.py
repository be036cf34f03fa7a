"""P3: tracking a hidden object with an anticipating head (CTRNN forward model).

One module per figure; ``_pipeline`` records the head, trains the models and runs the loop.
"""
