"""Learned forward models: what the robot's movements do to its images, learned from exploration.

- :class:`PixelForwardModel` (``pixel_mlp``): P1's Eq. 1, one small MLP per retina pixel;
- :class:`TransportForwardModel` (``transport``): each pixel a motor-conditioned softmax
  weighting of its 11 x 11 window (beyond Eq. 1, issue 15);
- :class:`SectorForwardModel` (``sector_mlp``): P2's 12-15-10 MLP over sector distances;
- :class:`CTRNN` (``ctrnn``): P3's continuous-time RNN with learned initial context states;
- ``registry``: a model directory's manifest ``kind`` selects its class
  (:func:`load_forward_model`); ``io``: the safetensors + JSON model-directory format.

Names are imported on first use (:mod:`anticipation._lazy`).
"""

from anticipation._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "PixelForwardModel": "pixel_mlp",
        "TransportForwardModel": "transport",
        "SectorForwardModel": "sector_mlp",
        "CTRNN": "ctrnn",
        "load_forward_model": "registry",
        "forward_model_class": "registry",
        "save_model_dir": "io",
        "load_model_dir": "io",
        "Rprop": "training",
    },
)
