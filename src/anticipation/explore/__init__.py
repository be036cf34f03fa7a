"""Exploration: the random movements a robot learns from, and the datasets they give.

- ``protocols``: each paper's exploration (:func:`collect`, :func:`make_protocol`);
- ``dataset``: the on-disk format (:class:`Dataset`, :func:`save_dataset`, :func:`load_dataset`);
- ``head_recording``: P3's recordings of the head;
- ``rosbag``: import of real robots' ROS bags into the same format;
- ``summary``: the figures of a dataset.

Names are imported on first use (:mod:`anticipation._lazy`).
"""

from anticipation._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "PROTOCOLS": "protocols",
        "collect": "protocols",
        "make_protocol": "protocols",
        "Dataset": "dataset",
        "save_dataset": "dataset",
        "load_dataset": "dataset",
        "load_training_dataset": "dataset",
        "SequenceRecording": "head_recording",
        "save_recording": "head_recording",
        "load_recording": "head_recording",
        "import_bag": "rosbag",
        "TYPESTORES": "_bag_read",
        "summary_figure": "summary",
    },
)
