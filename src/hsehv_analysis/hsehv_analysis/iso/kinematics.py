"""Vertical kinematics: velocity and distance from z (trapezoidal integration).

Run detection lives in :mod:`hsehv_analysis.iso.runs`, the stream clock in
:mod:`hsehv_analysis.iso.clock`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def integrate(data: FloatArray, fs: float) -> FloatArray:
    """Return the cumulative trapezoidal integral of data, starting at 0."""
    out = np.empty_like(data)
    if data.size == 0:
        return out
    out[0] = 0.0
    np.cumsum((data[1:] + data[:-1]) * (0.5 / fs), out=out[1:])
    return out


def velocity(accel: FloatArray, fs: float, *, at_rest_end: bool = True) -> FloatArray:
    """Return vertical velocity [m/s] from acceleration [m/s^2], starting at rest.

    Drift removal: a run starts and ends at rest, so a linear ramp is subtracted that brings the
    final velocity to zero; this equals removing a constant acceleration offset. With
    ``at_rest_end=False`` (a recording cut during motion) only the start is assumed at rest.
    """
    v = integrate(accel, fs)
    if at_rest_end and v.size > 1:
        v -= np.linspace(0.0, v[-1], v.size)
    return v


def distance(vel: FloatArray, fs: float) -> FloatArray:
    """Return travelled height [m] from velocity, 0 at the first sample."""
    return integrate(vel, fs)
