"""Exception classes of hsehv_analysis."""

from __future__ import annotations


class AnalysisError(Exception):
    """Base class of all hsehv_analysis errors.

    The message (``str(err)``) is public: it names the path and what is wrong (a line number, the
    expected header) and never quotes what was read from the file, so a node may send it to a DDS
    peer. ``detail`` holds what was read (column names, a cell, YAML keys): only for the file's own
    reader, at a command line (:func:`describe`); nodes never reply or log it.
    """

    def __init__(self, *args: object, detail: str = '') -> None:
        super().__init__(*args)
        self.detail = detail


def describe(err: BaseException) -> str:
    """The message of ``err`` with its :attr:`AnalysisError.detail`, for a command line."""
    text = str(err)
    detail = getattr(err, 'detail', '')
    return f'{text} ({detail})' if detail else text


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
