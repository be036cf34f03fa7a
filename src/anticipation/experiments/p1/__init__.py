"""P1 (Gaussier et al.): perception of distances, dead ends and passages through anticipation.

One module per figure; ``_pipeline`` builds the datasets and models, ``_judgments`` the
simulated judgments shared by the figures; ``variants`` registers every P1 experiment once more
for each forward model beyond Eq. 1.
"""
