"""What an active guide's sensors read: acceleration, angular acceleration, the gap at each shoe.

Sensors (one :class:`SensorReading` per sample): side-to-side acceleration at the mass centre,
angular acceleration about it, the gap at shoes 1-4 (rail deviation minus shoe displacement, i.e.
the shoe's deflection), each with white Gaussian noise of its own rms; and the car's height and
vertical speed from the drive (exact). A controller sees these and nothing else: not the rail, the
true state or the future.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..car import CarParameters
from ..errors import InvalidParameterError
from ..ride import G

DEFAULT_AY_NOISE = 0.3e-3 * G
"""Accelerometer noise, 0.3 mg rms [m/s^2]."""
DEFAULT_ATHETA_NOISE = 1.0e-3
"""Angular-acceleration noise [rad/s^2 rms]."""
DEFAULT_GAP_NOISE = 10.0e-6
"""Gap-sensor noise, 10 um rms [m]."""
NOISE_BLOCK = 4096
"""Samples of noise drawn at once (the sequence depends on the seed only)."""


@dataclass
class SensorReading:
    """One sample of the active guide's sensors (SI)."""

    dt: float
    """Sample period [s]."""
    car_height: float
    """Height of the car mass centre above the lowest landing [m] (from the drive)."""
    car_speed: float
    """Vertical speed of the car, + up [m/s] (from the drive)."""
    ay: float
    """Measured side-to-side acceleration at the mass centre [m/s^2]."""
    atheta: float
    """Measured angular acceleration about the mass centre [rad/s^2]."""
    gap: np.ndarray
    """Measured deflection at shoes 1-4: rail deviation minus shoe displacement [m], (4,)."""


def shoe_offsets(car: CarParameters) -> np.ndarray:
    """Heights of shoes 1-4 above the mass centre [m]: (l1, -l2, l1, -l2)."""
    return np.array([car.l1, -car.l2, car.l1, -car.l2])


class GuideSensorModel:
    """The sensors of one car, with seeded noise (``seed``: the same seed, the same noise)."""

    def __init__(
        self,
        *,
        car: CarParameters,
        dt: float,
        ay_noise: float = DEFAULT_AY_NOISE,
        atheta_noise: float = DEFAULT_ATHETA_NOISE,
        gap_noise: float = DEFAULT_GAP_NOISE,
        seed: int = 0,
    ) -> None:
        if not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0.0:
            msg = f'dt must be > 0, got {dt!r}'
            raise InvalidParameterError(msg)
        for name, value in (('ay_noise', ay_noise), ('atheta_noise', atheta_noise), ('gap_noise', gap_noise)):
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
                msg = f'{name} must be >= 0, got {value!r}'
                raise InvalidParameterError(msg)
        self.car = car
        self.dt = float(dt)
        self.ay_noise = float(ay_noise)
        self.atheta_noise = float(atheta_noise)
        self.gap_noise = float(gap_noise)
        self.seed = int(seed)
        self.offsets = shoe_offsets(car)
        self.reset()

    def reset(self) -> None:
        """A new run: the noise starts again from the seed."""
        self.rng = np.random.default_rng(self.seed)
        self.scale = np.array([self.ay_noise, self.atheta_noise] + [self.gap_noise] * 4)
        self.block = np.zeros((0, 6))
        self.used = 0

    def _noise(self) -> np.ndarray:
        if self.used >= self.block.shape[0]:
            self.block = self.rng.standard_normal((NOISE_BLOCK, 6)) * self.scale
            self.used = 0
        self.used += 1
        return self.block[self.used - 1]

    def read(
        self, *, state: np.ndarray, accel: np.ndarray, rail_u: np.ndarray, car_height: float, car_speed: float
    ) -> SensorReading:
        """Reading for the true state [y, theta, y', theta'], accelerations [y'', theta''] and
        rail deviation at shoes 1-4 ``rail_u`` [m]."""
        z = np.asarray(state, dtype=float).tolist()
        a = np.asarray(accel, dtype=float).tolist()
        noise = self._noise()
        gap = np.asarray(rail_u, dtype=float) - (z[0] - self.offsets * z[1]) + noise[2:]
        n = noise[:2].tolist()
        return SensorReading(
            dt=self.dt,
            car_height=float(car_height),
            car_speed=float(car_speed),
            ay=a[0] + n[0],
            atheta=a[1] + n[1],
            gap=gap,
        )
