"""Vertical motion of the car: constant speed (the paper) or a jerk-limited trip from rest to rest.

Heights are those of the car mass centre above the lowest landing [m], + up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InvalidParameterError


@dataclass(frozen=True)
class ConstantSpeed:
    """Constant vertical speed from ``start_height`` for ``duration`` seconds (paper Section 3)."""

    speed: float = 7.0
    """Vertical speed, + up [m/s]."""
    duration: float = 10.0
    """Length of the run [s]."""
    start_height: float = 0.0
    """Mass-centre height at t = 0 [m]."""

    def __post_init__(self):
        if not math.isfinite(self.speed) or self.speed == 0.0:
            raise InvalidParameterError(f'speed must be finite and non-zero, got {self.speed!r}')
        if not math.isfinite(self.duration) or self.duration <= 0.0:
            raise InvalidParameterError(f'duration must be > 0, got {self.duration!r}')
        if not math.isfinite(self.start_height):
            raise InvalidParameterError('start_height must be finite')

    def state(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(height [m], speed [m/s], acceleration [m/s^2]) at times t [s]."""
        t = np.asarray(t, dtype=float)
        return self.start_height + self.speed * t, np.full_like(t, self.speed), np.zeros_like(t)


@dataclass(frozen=True)
class JerkLimitedTrip:
    """A whole trip: rest, jerk-limited acceleration to rated speed, cruise, symmetric stop, rest.

    If the travel is too short to reach ``speed`` (or ``acceleration``), the peak values are lowered
    so the profile still starts and stops at rest with the given jerk limit.
    """

    travel: float = 100.0
    """Travel height, always positive [m]."""
    speed: float = 7.0
    """Rated speed [m/s]."""
    acceleration: float = 1.0
    """Maximum acceleration and deceleration [m/s^2]."""
    jerk: float = 1.5
    """Maximum jerk [m/s^3]."""
    direction: int = 1
    """+1 up, -1 down."""
    start_height: float = 0.0
    """Mass-centre height at the start [m]."""
    dwell: float = 2.0
    """Time at rest before departure and after arrival [s]."""
    _segments: tuple = field(init=False, repr=False, compare=False)
    _accel_time: float = field(init=False, repr=False, compare=False, default=0.0)

    def __post_init__(self):
        for name in ('travel', 'speed', 'acceleration', 'jerk'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise InvalidParameterError(f'{name} must be > 0, got {value!r}')
        if self.direction not in (1, -1):
            raise InvalidParameterError(f'direction must be +1 or -1, got {self.direction!r}')
        if not math.isfinite(self.dwell) or self.dwell < 0.0:
            raise InvalidParameterError(f'dwell must be >= 0, got {self.dwell!r}')
        object.__setattr__(self, '_segments', self._plan())

    @staticmethod
    def _accel_phase(v: float, a: float, j: float) -> tuple[float, float, float]:
        """(peak acceleration, constant-acceleration time, distance) to go from 0 to v."""
        if v * j < a * a:
            a = math.sqrt(v * j)
        tj = a / j
        ta = v / a - tj
        duration = 2 * tj + ta
        return a, ta, 0.5 * v * duration

    def _plan(self) -> tuple[tuple[float, float], ...]:
        j = self.jerk
        v = self.speed
        a, ta, dist = self._accel_phase(v, self.acceleration, j)
        if 2 * dist > self.travel:
            lo, hi = 0.0, v
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if 2 * self._accel_phase(mid, self.acceleration, j)[2] > self.travel:
                    hi = mid
                else:
                    lo = mid
            v = lo
            a, ta, dist = self._accel_phase(v, self.acceleration, j)
        tj = a / j
        object.__setattr__(self, '_accel_time', 2 * tj + ta)
        cruise = max(0.0, (self.travel - 2 * dist) / v)
        # (duration, jerk) pieces; the motion state is integrated exactly piece by piece.
        pieces = [
            (self.dwell, 0.0),
            (tj, j),
            (ta, 0.0),
            (tj, -j),
            (cruise, 0.0),
            (tj, -j),
            (ta, 0.0),
            (tj, j),
            (self.dwell, 0.0),
        ]
        return tuple((d, jj) for d, jj in pieces if d > 0.0)

    @property
    def duration(self) -> float:
        """Whole trip including both dwells [s]."""
        return float(sum(d for d, _ in self._segments))

    def boundaries(self) -> tuple[float, float, float, float]:
        """Times of departure, end of acceleration, start of deceleration and arrival [s]."""
        t0 = self.dwell
        t3 = self.duration - self.dwell
        return t0, t0 + self._accel_time, t3 - self._accel_time, t3

    def state(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(height [m], speed [m/s], acceleration [m/s^2]) at times t [s]; rest outside the trip."""
        t = np.asarray(t, dtype=float)
        h = np.full(t.shape, 0.0)
        v = np.zeros(t.shape)
        a = np.zeros(t.shape)
        t_start, h0, v0, a0 = 0.0, 0.0, 0.0, 0.0
        for duration, jerk in self._segments:
            mask = (t >= t_start) & (t < t_start + duration)
            tau = t[mask] - t_start
            a[mask] = a0 + jerk * tau
            v[mask] = v0 + a0 * tau + 0.5 * jerk * tau**2
            h[mask] = h0 + v0 * tau + 0.5 * a0 * tau**2 + jerk * tau**3 / 6.0
            h0 = h0 + v0 * duration + 0.5 * a0 * duration**2 + jerk * duration**3 / 6.0
            v0 = v0 + a0 * duration + 0.5 * jerk * duration**2
            a0 = a0 + jerk * duration
            t_start += duration
        after = t >= t_start
        h[after] = h0
        v[after] = 0.0
        a[after] = 0.0
        s = float(self.direction)
        return self.start_height + s * h, s * v, s * a


def motion_from_config(cfg: dict):
    """Build a motion from a plain dict (``type``: constant or trip, plus its fields)."""
    cfg = dict(cfg)
    kind = cfg.pop('type', 'trip')
    try:
        if kind == 'constant':
            return ConstantSpeed(**cfg)
        if kind == 'trip':
            return JerkLimitedTrip(**cfg)
    except TypeError as exc:
        raise InvalidParameterError(f'bad fields for motion {kind!r}: {exc}') from exc
    raise InvalidParameterError(f'unknown motion type {kind!r} (constant, trip)')
