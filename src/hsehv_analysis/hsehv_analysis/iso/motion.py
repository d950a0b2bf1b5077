"""Motion metrics of a run: acceleration, deceleration, jerk, velocity, distance."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hsehv_analysis.iso.vibration import nearest_rank

FloatArray = npt.NDArray[np.float64]

JERK_WINDOW_S = 0.5
"""Length of the least-squares line whose slope is the jerk [s] (assumed)."""
MIN_PHASE_S = 0.2
"""An acceleration or deceleration phase shorter than this is reported as absent [s]."""


@dataclass
class MotionMetrics:
    """Motion metrics of one run (SI units; deceleration as positive numbers)."""

    v_max: float
    v95: float
    a_max: float
    a95: float
    d_max: float
    d95: float
    jerk_max: float
    distance: float
    duration: float
    direction: int
    """+1 up, -1 down."""
    absent: tuple[str, ...] = ()
    """Phases ("acceleration", "deceleration") not in the data or cut by its end; their metrics are NaN."""


def lsq_slope(data: FloatArray, fs: float, window_s: float = JERK_WINDOW_S) -> FloatArray:
    """Return the slope of the centred least-squares line over window_s at each sample.

    Edges, where the window does not fit, are NaN.
    """
    m = max(3, round(window_s * fs) | 1)
    out = np.full(data.size, np.nan)
    if data.size < m:
        return out
    k = np.arange(m, dtype=np.float64) - (m - 1) / 2.0
    kernel = k[::-1] / (np.sum(k * k) / fs)
    half = m // 2
    out[half : data.size - half] = np.convolve(data, kernel, mode='valid')
    return out


def motion_metrics(
    accel: FloatArray,
    vel: FloatArray,
    dist: FloatArray,
    fs: float,
    idx: tuple[int, int, int, int],
    jerk: FloatArray | None = None,
) -> MotionMetrics:
    """Return motion metrics from low-passed acceleration, velocity and distance.

    a_max/A95 over phase 0-1 and d_max/D95 over phase 2-3 (A95, D95: nearest-rank 95th
    percentile of the signed samples in the phase, assumed), V95 over 1-2, jerk over 0-3.
    A phase shorter than MIN_PHASE_S, cut by the end of the data, or without acceleration in the
    direction of travel is absent: its metrics are NaN (never a negative deceleration).
    """
    i0, i1, i2, i3 = idx
    speed = np.abs(vel)
    direction = 1 if vel[int(np.argmax(speed))] >= 0 else -1
    a = direction * accel
    if jerk is None:
        jerk = lsq_slope(accel, fs)
    acc = a[i0 : i1 + 1]
    dec = -a[i2 : i3 + 1]
    shortest = max(3, round(MIN_PHASE_S * fs))
    absent = []
    if acc.size < shortest or not acc.max() > 0:
        absent.append('acceleration')
        acc = acc[:0]
    if dec.size < shortest or i3 >= a.size - 1 or not dec.max() > 0:
        absent.append('deceleration')
        dec = dec[:0]
    jw = np.abs(jerk[i0 : i3 + 1])
    jw = jw[np.isfinite(jw)]
    return MotionMetrics(
        v_max=float(speed[i0 : i3 + 1].max()) if i3 >= i0 else math.nan,
        v95=nearest_rank(speed[i1 : i2 + 1]) if i2 > i1 else math.nan,
        a_max=float(acc.max()) if acc.size else math.nan,
        a95=nearest_rank(acc),
        d_max=float(dec.max()) if dec.size else math.nan,
        d95=nearest_rank(dec),
        jerk_max=float(jw.max()) if jw.size else math.nan,
        distance=float(abs(dist[i3] - dist[i0])),
        duration=float(i3 - i0) / fs,
        direction=direction,
        absent=tuple(absent),
    )
