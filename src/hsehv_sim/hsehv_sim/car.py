"""Car and guide-system parameters of the 2-DOF model and its matrices (paper eq 9-10).

Coordinates: ``y`` horizontal displacement of the car mass centre [m], ``theta`` rotation about it
[rad]. Shoes 1 and 3 sit ``l1`` above the mass centre, shoes 2 and 4 ``l2`` below it. The horizontal
displacement of a car point ``p`` metres above the mass centre is ``y - p * theta`` (paper eq 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .errors import InvalidParameterError


@dataclass(frozen=True)
class CarParameters:
    """Design of the car and its guide system, SI units."""

    m: float
    """Mass of the empty car system [kg]."""
    J: float
    """Moment of inertia about the mass centre [kg m^2]."""
    k: float
    """Equivalent stiffness of one guide shoe [N/m]."""
    c: float
    """Equivalent damping of one guide shoe [N s/m]."""
    l1: float
    """Distance from the mass centre up to the upper shoes [m]."""
    l2: float
    """Distance from the mass centre down to the lower shoes [m]."""
    load: float = 0.0
    """Passenger load, added to the mass (not to J, as in the paper) [kg]."""

    @property
    def L(self) -> float:
        """Distance between upper and lower shoes [m]."""
        return self.l1 + self.l2

    @property
    def total_mass(self) -> float:
        """Car mass plus passenger load [kg]."""
        return self.m + self.load

    def __post_init__(self) -> None:
        """Raise InvalidParameterError naming the first invalid field: an invalid car cannot exist."""
        for name in ('m', 'J', 'k', 'c', 'l1', 'l2', 'load'):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidParameterError(f'{name} must be a finite number, got {value!r}')
        for name in ('m', 'J', 'k', 'l1', 'l2'):
            if getattr(self, name) <= 0.0:
                raise InvalidParameterError(f'{name} must be > 0, got {getattr(self, name)!r}')
        if self.c < 0.0:
            raise InvalidParameterError(f'c must be >= 0, got {self.c!r}')
        if self.load < 0.0:
            raise InvalidParameterError(f'load must be >= 0, got {self.load!r}')

    def validate(self) -> CarParameters:
        """Return self: construction has validated already (kept for callers written before that)."""
        return self

    def with_shoe_distance(self, L: float) -> CarParameters:
        """Same car with shoe distance ``L``, keeping ``l2`` (the paper's convention, l1 = L - l2)."""
        return replace(self, l1=L - self.l2)

    def mass_matrix(self) -> np.ndarray:
        """M of eq 10 [kg, kg m^2]."""
        return np.array([[self.total_mass, 0.0], [0.0, self.J]])

    def damping_matrix(self) -> np.ndarray:
        """C = c G of eq 10."""
        return self.c * geometry_matrix(self.l1, self.l2)

    def stiffness_matrix(self) -> np.ndarray:
        """K = k G of eq 10."""
        return self.k * geometry_matrix(self.l1, self.l2)

    def input_matrix(self) -> np.ndarray:
        """B (2 x 4) with Q = B (k u + c u_dot) for shoe excitations u of shoes 1-4 (eq 9)."""
        return shoe_input_matrix(self.l1, self.l2)

    def as_dict(self) -> dict[str, float]:
        """Plain dict of the fields, SI units."""
        return {
            'm': self.m,
            'J': self.J,
            'k': self.k,
            'c': self.c,
            'l1': self.l1,
            'l2': self.l2,
            'load': self.load,
        }


def geometry_matrix(l1, l2) -> np.ndarray:
    """G with C = c G and K = k G; broadcasts over arrays (result shape ``(..., 2, 2)``)."""
    l1 = np.asarray(l1, dtype=float)
    l2 = np.asarray(l2, dtype=float)
    off = 2.0 * (l2 - l1)
    g = np.empty(np.broadcast(l1, l2).shape + (2, 2))
    g[..., 0, 0] = 4.0
    g[..., 0, 1] = off
    g[..., 1, 0] = off
    g[..., 1, 1] = 2.0 * (l1**2 + l2**2)
    return g


def shoe_input_matrix(l1, l2) -> np.ndarray:
    """B (``(..., 2, 4)``): generalised force per unit spring/damper force at shoes 1-4."""
    l1 = np.asarray(l1, dtype=float)
    l2 = np.asarray(l2, dtype=float)
    b = np.empty(np.broadcast(l1, l2).shape + (2, 4))
    b[..., 0, :] = 1.0
    b[..., 1, 0] = -l1
    b[..., 1, 1] = l2
    b[..., 1, 2] = -l1
    b[..., 1, 3] = l2
    return b


CAR_RANGES: dict[str, tuple[float, float]] = {
    'm': (1.0, 1.0e6),
    'J': (1.0, 1.0e7),
    'k': (1.0, 1.0e9),
    'c': (0.0, 1.0e7),
    'l1': (0.01, 50.0),
    'l2': (0.01, 50.0),
    'load': (0.0, 1.0e5),
}
"""The ranges a node accepts for each car parameter [kg, kg m^2, N/m, N s/m, m, m, kg]: the
simulator's parameters, and the optimiser's bounds, car and Evaluate requests (one table)."""
SHOE_DISTANCE_RANGE = (CAR_RANGES['l1'][0] + CAR_RANGES['l2'][0], CAR_RANGES['l1'][1] + CAR_RANGES['l2'][1])
"""Range of the shoe distance L = l1 + l2 [m]."""


def car_range(name: str) -> dict[str, float]:
    """``low=..., high=...`` of car parameter ``name`` (a key of :data:`CAR_RANGES`), as a node's
    parameter spec takes them."""
    low, high = CAR_RANGES[name]
    return {'low': low, 'high': high}


KLK2 = CarParameters(m=1535.0, J=8090.0, k=1.0e5, c=1000.0, l1=2.8, l2=3.7)
"""The KLK2 high-speed elevator of the paper's Table 1 (initial design, empty car)."""

KLK2_RATED_LOAD = 1600.0
"""Rated load of the KLK2 [kg] (Table 1)."""

KLK2_RATED_SPEED = 7.0
"""Rated speed of the KLK2 [m/s]."""
