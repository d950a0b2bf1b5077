"""Exception classes of hsehv_analysis."""

from __future__ import annotations


class AnalysisError(Exception):
    """Base class of all hsehv_analysis errors."""


class RecordingError(AnalysisError):
    """A recording is unreadable, corrupt, truncated, empty or inconsistent."""


class UnsupportedFormatError(RecordingError):
    """The file format is not recognised."""


class TopicNotFoundError(RecordingError):
    """The requested topic, or any usable acceleration topic, is not in the bag."""


class NoRunError(AnalysisError):
    """A recording holds no detectable run."""


class ConfigError(AnalysisError):
    """An option, boundary mode or limit preset is invalid."""
