"""One error hierarchy for the whole library.

Every error the library raises on purpose derives from :class:`AnticipationError`, so a caller can
catch them all at once. Messages name the file, the field, the bad value and the allowed range,
and where possible suggest a fix (see ``STYLE.md``).
"""

from __future__ import annotations


class AnticipationError(Exception):
    """Base class of every error raised on purpose by ``anticipation``."""


class ConfigError(AnticipationError, ValueError):
    """A parameter or option is outside its allowed range."""


class SceneError(AnticipationError, ValueError):
    """A scene file is malformed or describes an impossible world."""


class DatasetError(AnticipationError, ValueError):
    """A dataset file is missing fields, has wrong shapes or dtypes, or values out of range."""


class ModelFileError(AnticipationError, ValueError):
    """A model directory is missing, corrupted, or does not match what the caller expects."""


class NotFittedError(AnticipationError, RuntimeError):
    """A fitted-state method was called on an estimator before ``fit``."""


class ImportBagError(AnticipationError, ValueError):
    """A robot recording (ROS bag) cannot be turned into a dataset."""


class ExperimentError(AnticipationError, RuntimeError):
    """An experiment could not be run with the given inputs."""


class ConvergenceWarning(UserWarning):
    """An iterative fit stopped before it converged; the result may still be usable."""
