"""Synthetic lift trips (jerk-limited S-curve) for tests, examples and benchmarks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hsehv_analysis.recordings.recording import Recording

FloatArray = npt.NDArray[np.float64]


@dataclass
class Trip:
    """A synthetic trip and its true boundaries (times from the recording start) [s]."""

    recording: Recording
    boundaries: tuple[float, float, float, float]
    v_max: float
    a_max: float
    jerk: float
    distance: float


def s_curve(t: FloatArray, t0: float, v: float, a: float, j: float, cruise: float) -> FloatArray:
    """Return the vertical acceleration of an S-curve trip starting at t0 (up if v > 0)."""
    sign = 1.0 if v >= 0 else -1.0
    v = abs(v)
    tj = a / j
    ta = v / a - tj
    if ta < 0:
        msg = 'v, a and j give no constant-acceleration phase; lower a or raise v'
        raise ValueError(msg)
    # Knots of the acceleration phase: ramp up, hold, ramp down.
    acc_knots = np.array([0.0, tj, tj + ta, 2 * tj + ta])
    acc_vals = np.array([0.0, a, a, 0.0])
    t_acc = acc_knots[-1]
    knots = np.concatenate([acc_knots, t_acc + cruise + acc_knots])
    vals = np.concatenate([acc_vals, -acc_vals])
    return sign * np.interp(t - t0, knots, vals, left=0.0, right=0.0)


def trip(
    *,
    fs: float = 512.0,
    v: float = 2.5,
    a: float = 1.0,
    j: float = 1.0,
    cruise: float = 8.0,
    pre: float = 5.0,
    post: float = 3.0,
    t_start: float = 0.0,
    y_amp: float = 0.05,
    y_freq: float = 1.5,
    x_amp: float = 0.02,
    x_freq: float = 3.0,
    z_amp: float = 0.03,
    z_freq: float = 6.0,
    noise: float = 0.002,
    sound: bool = False,
    seed: int = 0,
) -> Trip:
    """Return one trip: rest, S-curve travel with sinusoidal vibration plus noise, rest."""
    rng = np.random.default_rng(seed)
    tj = a / j
    ta = abs(v) / a - tj
    t_acc = 2 * tj + ta
    duration = pre + 2 * t_acc + cruise + post
    n = int(round(duration * fs))
    t = np.arange(n) / fs
    z = s_curve(t, pre, v, a, j, cruise)
    moving = (t > pre) & (t < pre + 2 * t_acc + cruise)
    env = moving.astype(float)
    x = x_amp * np.sin(2 * np.pi * x_freq * t) * env + noise * rng.standard_normal(n)
    y = y_amp * np.sin(2 * np.pi * y_freq * t + 0.3) * env + noise * rng.standard_normal(n)
    z = z + z_amp * np.sin(2 * np.pi * z_freq * t + 0.7) * env + noise * rng.standard_normal(n)
    snd = 50.0 + 5.0 * env + 0.5 * rng.standard_normal(n) if sound else None
    dist = abs(v) * (t_acc + cruise)
    rec = Recording(
        times=t + t_start, x=x, y=y, z=z, sound=snd, source='synthetic', sample_rate=fs, origin=t_start
    )
    b = (pre, pre + t_acc, pre + t_acc + cruise, pre + 2 * t_acc + cruise)
    return Trip(rec, b, abs(v), a, j, dist)
