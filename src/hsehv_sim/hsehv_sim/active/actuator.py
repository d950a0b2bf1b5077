"""Active guide actuators: command -> transport delay -> first-order lag -> saturation.

One actuator at each guide shoe (shoes 1-4 as in :mod:`hsehv_sim.excitation`; + towards +y). The
model is discrete at the loop's sample period ``dt``: the delay is a whole number of samples
(``round(delay_s / dt)``), the lag is the exact zero-order-hold discretisation of
``tau f' = c - f`` with ``tau = 1 / (2 pi bandwidth_hz)``, and the lag's output is clipped to
``+-force_limit``. The force returned by :meth:`ActuatorModel.push` acts on the car, held, over the
step that follows the command.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..errors import InvalidParameterError

DEFAULT_DELAY_S = 0.002
"""Transport delay of the actuator and its drive [s]."""
DEFAULT_BANDWIDTH_HZ = 20.0
"""Corner frequency of the actuator's first-order lag [Hz]."""
DEFAULT_FORCE_LIMIT = 300.0
"""Largest force one actuator gives [N]."""
FORCE_LIMIT_RANGE = (0.0, 1.0e6)
"""Range of a node's force_limit parameter [N] (the simulator's and the guide controller's)."""


class ActuatorModel:
    """Four actuators (shoes 1-4) sampled every ``dt`` seconds."""

    def __init__(
        self,
        *,
        dt: float,
        delay_s: float = DEFAULT_DELAY_S,
        bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
        force_limit: float = DEFAULT_FORCE_LIMIT,
    ) -> None:
        for name, value in (('dt', dt), ('bandwidth_hz', bandwidth_hz), ('force_limit', force_limit)):
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0.0:
                msg = f'{name} must be > 0, got {value!r}'
                raise InvalidParameterError(msg)
        if not isinstance(delay_s, (int, float)) or not math.isfinite(delay_s) or delay_s < 0.0:
            msg = f'delay_s must be >= 0, got {delay_s!r}'
            raise InvalidParameterError(msg)
        self.dt = float(dt)
        self.delay_s = float(delay_s)
        self.bandwidth_hz = float(bandwidth_hz)
        self.force_limit = float(force_limit)
        self.delay_samples = int(round(self.delay_s / self.dt))
        """The delay as a whole number of samples [1]."""
        self.tau = 1.0 / (2.0 * math.pi * self.bandwidth_hz)
        """Time constant of the lag [s]."""
        self.pole = math.exp(-self.dt / self.tau)
        """Discrete pole of the lag: f[n] = pole f[n-1] + (1 - pole) c[n - delay] [1]."""
        self.reset()

    def reset(self) -> None:
        """A new run: no force, nothing in the delay line."""
        self.queue: deque[np.ndarray] = deque(np.zeros(4) for _ in range(self.delay_samples))
        self.state = np.zeros(4)

    def push(self, command: np.ndarray) -> np.ndarray:
        """Take the command [N] (4,) of this sample; return the force [N] (4,) acting on the car over
        the next step. A non-finite command raises ValueError (the caller holds zero instead)."""
        c = np.asarray(command, dtype=float).reshape(-1)
        if c.shape != (4,):
            msg = f'an actuator command needs 4 forces, got {c.size}'
            raise ValueError(msg)
        if not math.isfinite(sum(c.tolist())):  # Python floats: any NaN or inf (or an absurd size)
            msg = 'non-finite actuator command'
            raise ValueError(msg)
        if self.delay_samples:
            self.queue.append(c.copy())
            c = self.queue.popleft()
        self.state = self.pole * self.state + (1.0 - self.pole) * c
        lim = self.force_limit
        state = self.state.tolist()
        if max(state) <= lim and min(state) >= -lim:  # within the limit: no clipping needed
            return self.state.copy()
        return np.minimum(np.maximum(self.state, -lim), lim)
