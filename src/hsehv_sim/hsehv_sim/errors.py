"""Exceptions of the simulator library."""


class SimulatorError(Exception):
    """Base class of hsehv_sim errors."""


class InvalidParameterError(SimulatorError, ValueError):
    """A model, profile or motion parameter is out of its valid range."""


class ProfileFileError(SimulatorError):
    """A rail survey file cannot be read or holds invalid data."""
