"""Exceptions of the control library."""


class ControllerError(ValueError):
    """A controller cannot be made: bad option, force limit, car, or an unstable design (one line)."""


class TuneCancelled(Exception):
    """A tuning run stopped through its cancel callback."""
