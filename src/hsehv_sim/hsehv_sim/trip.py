"""Sampled excitation: any rail profile and any motion, by precise integration with linear loads."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .car import CarParameters
from .errors import InvalidParameterError
from .excitation import shoe_excitation
from .motion import ConstantSpeed, JerkLimitedTrip
from .pim import StreamingIntegrator
from .rail import RailProfile
from .statespace import CarSystem, point_row


@dataclass
class SampledResponse:
    """Response of one design to sampled shoe excitation."""

    state: np.ndarray
    """[y, theta, y', theta'] [m, rad, m/s, rad/s], (N, 4)."""
    acceleration: np.ndarray
    """[y'', theta''] [m/s^2, rad/s^2], (N, 2)."""
    point_acceleration: np.ndarray
    """Horizontal acceleration at the chosen point [m/s^2], (N,)."""


def simulate_sampled(
    car: CarParameters,
    u: np.ndarray,
    u_dot: np.ndarray,
    dt: float,
    *,
    point: float = 0.0,
    z0: np.ndarray | None = None,
    start: str = 'rest',
) -> SampledResponse:
    """Integrate under shoe excitation sampled every ``dt`` seconds, from rest (or ``z0``) or, with
    ``start='equilibrium'``, from the static equilibrium under the first sample."""
    u = np.asarray(u, dtype=float)
    u_dot = np.asarray(u_dot, dtype=float)
    if u.ndim != 2 or u.shape[1] != 4 or u_dot.shape != u.shape:
        raise InvalidParameterError('excitation must be two (N, 4) arrays of shoe displacement and velocity')
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(u_dot))):
        raise InvalidParameterError('excitation holds non-finite samples')
    if not np.isfinite(dt) or dt <= 0.0:
        raise InvalidParameterError(f'dt must be > 0, got {dt!r}')
    system = CarSystem(car)
    integrator = StreamingIntegrator(system.h, dt, z0=z0, start=start)
    state, deriv = integrator.push(system.load(u, u_dot))
    return SampledResponse(
        state=state, acceleration=deriv[:, 2:], point_acceleration=deriv[:, 2:] @ point_row(point)
    )


@dataclass
class TripResult:
    """A simulated trip: motion, excitation and the car's horizontal response."""

    t: np.ndarray
    """Sample times from the start of the trip [s], (N,)."""
    height: np.ndarray
    """Mass-centre height [m], (N,)."""
    speed: np.ndarray
    """Vertical speed [m/s], (N,)."""
    vertical_acceleration: np.ndarray
    """Vertical acceleration of the trip, gravity excluded [m/s^2], (N,)."""
    displacement: np.ndarray
    """Rail deviation at shoes 1-4 [m], (N, 4)."""
    velocity: np.ndarray
    """Time derivative of the shoe displacements [m/s], (N, 4)."""
    response: SampledResponse
    """Horizontal response of the car."""
    point: float
    """Height of the evaluated point above the mass centre [m]."""

    @property
    def floor_acceleration(self) -> np.ndarray:
        """Horizontal acceleration at the evaluated point [m/s^2], (N,)."""
        return self.response.point_acceleration


def trip_excitation(
    rail: RailProfile,
    motion: ConstantSpeed | JerkLimitedTrip,
    *,
    l1: float,
    l2: float,
    dt: float,
    duration: float | None = None,
):
    """Sample times, motion and shoe excitation of a trip of shoes ``l1`` above and ``l2`` below the
    mass centre [m], sampled every ``dt`` [s] over ``duration`` (default: the motion's) [s].

    Returns (t [s], height [m], speed [m/s], vertical acceleration [m/s^2], shoe displacements u (N, 4)
    [m], shoe velocities u' (N, 4) [m/s]).
    """
    if not np.isfinite(dt) or dt <= 0.0:
        raise InvalidParameterError(f'dt must be > 0, got {dt!r}')
    for name, value in (('l1', l1), ('l2', l2)):
        if not np.isfinite(value) or value <= 0.0:
            raise InvalidParameterError(f'{name} must be > 0, got {value!r}')
    if duration is None:
        duration = motion.duration
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    height, speed, accel = motion.state(t)
    u, u_dot = shoe_excitation(rail, height, speed, l1, l2)
    return t, height, speed, accel, u, u_dot


def simulate_trip(
    car: CarParameters,
    *,
    rail: RailProfile,
    motion: ConstantSpeed | JerkLimitedTrip,
    dt: float = 1.0e-3,
    point: float = 0.0,
    start: str = 'equilibrium',
) -> TripResult:
    """Simulate a whole trip: shoes read the rail at their own heights as the car moves. The car
    starts in static equilibrium on its shoes (``start='equilibrium'``) or at y = theta = 0 ('rest')."""
    t, height, speed, accel, u, u_dot = trip_excitation(rail, motion, l1=car.l1, l2=car.l2, dt=dt)
    response = simulate_sampled(car, u, u_dot, dt, point=point, start=start)
    return TripResult(
        t=t,
        height=height,
        speed=speed,
        vertical_acceleration=accel,
        displacement=u,
        velocity=u_dot,
        response=response,
        point=point,
    )
