"""Perception: what the robot computes from its camera images (no world, no ground truth).

- :class:`Retina` (``retina``): P1's 40 x 40 red-contrast retina and its frontal sectors;
- :class:`SectorSensor` (``sectors``): P2's 10 sector distances;
- ``blob``: P3's green-cup blob (mask, centre, seen or not);
- ``obstacles``: obstacle blobs of a retina image and how they survive a mental simulation.

Names are imported on first use (:mod:`anticipation._lazy`).
"""

from anticipation._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Retina": "retina",
        "red_contrast": "retina",
        "frontal_sectors": "retina",
        "frontal_sectors_batch": "retina",
        "SectorSensor": "sectors",
        "N_SECTORS": "sectors",
        "p2_geometry": "sectors",
        "p2_sensor": "sectors",
        "green_mask": "blob",
        "largest_blob_center": "blob",
        "is_seen": "blob",
        "blobs": "obstacles",
        "match_blobs": "obstacles",
    },
)
