"""The simulated worlds: what a real robot would be, and the ground truth to score against.

- scenes (``scene``): bricks, border, robot pose, YAML I/O, the shipped set-ups;
- the Pioneer 2-AT (``robot``, ``footprint``, ``pioneer``): kinematics, speed noise, contact;
- its omnidirectional camera (``omnicam``), rendering on :mod:`anticipation.camera`'s geometry;
- the NAO head with the cup (``head``, ``head_env``) for P3;
- validation scenes (``validation``) apart from the papers' test set-ups.

Perception and planning never import this package (import-linter contract); names are
imported on first use (:mod:`anticipation._lazy`).
"""

from anticipation._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Pose": "scene",
        "Brick": "scene",
        "Border": "scene",
        "Scene": "scene",
        "load_scene": "scene",
        "save_scene": "scene",
        "load_shipped": "scene",
        "shipped_scene_paths": "scene",
        "p2_circle_scene": "scene",
        "PioneerWorld": "pioneer",
        "MoveResult": "robot",
        "move": "robot",
        "arc": "robot",
        "OmniCamera": "omnicam",
        "p2_camera": "omnicam",
        "HeadWorld": "head",
        "NaoHeadEnv": "head_env",
        "validation_arenas": "validation",
        "validation_deadends": "validation",
        "validation_distances": "validation",
    },
)
