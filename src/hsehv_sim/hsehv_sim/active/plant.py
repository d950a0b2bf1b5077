"""The car with active guides, stepped sample by sample: plant + actuators + sensors, in lockstep
with a controller.

Per sample ``n`` (period ``dt``): the sensors read the state at ``t[n]`` (accelerations with the
force that acted just before, ``f[n-1]``); the controller answers with a command; the actuator
model turns it into the force ``f[n]`` held over ``[t[n], t[n+1])``; the precise integrator
(:class:`hsehv_sim.pim.StreamingIntegrator`: rail load linear between samples, force held) gives the
state at ``t[n+1]``. The forces enter eq 9 as ``Q += [f1 + f2 + f3 + f4, l2 (f2 + f4) - l1 (f1 + f3)]``.

:class:`ActiveRide` is the stepper (used by ``python -m hsehv_control evaluate`` and by the simulator
node's active mode, so both give the same numbers); :func:`simulate_active` rides a whole motion
over a rail with a controller callback.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..car import CarParameters
from ..errors import InvalidParameterError
from ..motion import ConstantSpeed, JerkLimitedTrip
from ..pim import LinearLoadStepper
from ..rail import RailProfile
from ..statespace import CarSystem
from ..trip import trip_excitation
from .actuator import ActuatorModel
from .sensors import GuideSensorModel, SensorReading


@dataclass
class ActiveResult:
    """One ride of the active car, one row per sample (SI)."""

    t: np.ndarray
    """Sample times [s], (N,)."""
    height: np.ndarray
    """Mass-centre height [m], (N,)."""
    speed: np.ndarray
    """Vertical speed [m/s], (N,)."""
    u: np.ndarray
    """Rail deviation at shoes 1-4 [m], (N, 4)."""
    v: np.ndarray
    """Its rate [m/s], (N, 4)."""
    force: np.ndarray
    """Force acting on the car at shoes 1-4 over the step from each sample [N], (N, 4)."""
    command: np.ndarray
    """Commanded force at shoes 1-4 (zero where the answer was missing or non-finite) [N], (N, 4)."""
    state: np.ndarray
    """[y, theta, y', theta'] at each sample [m, rad, m/s, rad/s], (N, 4)."""
    acceleration: np.ndarray
    """[y'', theta''] at each sample with that row's force [m/s^2, rad/s^2], (N, 2)."""
    measured_ay: np.ndarray
    """What the accelerometer read [m/s^2], (N,)."""
    measured_atheta: np.ndarray
    """What the angular-acceleration sensor read [rad/s^2], (N,)."""
    measured_gap: np.ndarray
    """What the gap sensors read at shoes 1-4 [m], (N, 4)."""
    missing: int
    """Samples whose command was missing or non-finite (zero commanded instead) [1]."""

    @property
    def ay(self) -> np.ndarray:
        """True side-to-side acceleration of the mass centre [m/s^2], (N,)."""
        return self.acceleration[:, 0]


class ActiveRide:
    """Plant, actuators and sensors of one car, stepped one sample at a time.

    ``start(...)`` gives the reading of sample 0; each ``advance(command, ...)`` applies the answer
    to the last reading and returns the reading of the next sample; ``finish(command)`` applies the
    answer to the last reading (it sets the last row's force); :meth:`result` returns the rows.
    A command that is None or not finite holds zero (counted in ``missing``).
    """

    def __init__(
        self,
        car: CarParameters,
        *,
        dt: float,
        actuator: ActuatorModel | None = None,
        sensors: GuideSensorModel | None = None,
        start: str = 'equilibrium',
    ) -> None:
        if not np.isfinite(dt) or dt <= 0.0:
            msg = f'dt must be > 0, got {dt!r}'
            raise InvalidParameterError(msg)
        self.car = car
        self.dt = float(dt)
        self.system = CarSystem(car)
        self.actuator = actuator if actuator is not None else ActuatorModel(dt=dt)
        self.sensors = sensors if sensors is not None else GuideSensorModel(car=car, dt=dt)
        for name, part in (('actuator', self.actuator), ('sensors', self.sensors)):
            if abs(part.dt - self.dt) > 1e-12 * self.dt:
                msg = f'the {name} model samples every {part.dt:g} s, the ride every {self.dt:g} s'
                raise InvalidParameterError(msg)
        if start not in ('rest', 'equilibrium'):
            msg = f"start must be 'rest' or 'equilibrium', got {start!r}"
            raise InvalidParameterError(msg)
        self.initial = start
        self.started = False
        # One step of the precise integrator (LinearLoadStepper: rail load linear between samples)
        # with the force held, written as z[n+1] = T z[n] + P0 w[n] + P1 w[n+1] + Pf f[n] for the
        # rail excitation w = [u, v] (8,): the same arithmetic as StreamingIntegrator.push(held=...)
        # folded into constant matrices, so that one sample costs four small products.
        sys_ = self.system
        st = LinearLoadStepper(sys_.h, self.dt)
        self.load = np.hstack([sys_.rd, sys_.rv])  # r = load @ w
        self.h_inv = st.h_inv
        hr = st.h_inv @ self.load
        fm = st.f_matrix
        self.t_matrix = st.t_matrix
        self.p0 = fm @ hr / self.dt - fm @ self.load + hr
        self.p1 = -fm @ hr / self.dt - hr
        self.pf = -fm @ sys_.rf
        # accelerations [y'', theta''] = acc @ [z, w, f]; next state = step @ [z, w0, w1, f]
        self.acc = np.hstack([sys_.h[2:, :], self.load[2:, :], sys_.rf[2:, :]])
        self.step_matrix = np.hstack([self.t_matrix, self.p0, self.p1, self.pf])
        # per-sample work on arrays of 2-20 values: ndarray.dot into preallocated operands and
        # Python-float checks (``@``, concatenate and reductions cost several times more at this size)
        self._step_in = np.zeros(24)  # [z, w0, w1, f]
        self._acc_in = np.zeros(16)  # [z, w, f]

    def start(self, *, u: np.ndarray, v: np.ndarray, height: float, speed: float) -> SensorReading:
        """Begin a run at rest or equilibrium under the rail deviation u [m] and rate v [m/s] of shoes 1-4."""
        self.actuator.reset()
        self.sensors.reset()
        self.rows: list[tuple] = []
        self.missing = 0
        self._sample(u, v, height, speed)
        self.z = -self.h_inv @ (self.load @ self.w) if self.initial == 'equilibrium' else np.zeros(4)
        self.f = np.zeros(4)
        self.started = True
        return self._read()

    def _sample(self, u, v, height, speed) -> None:
        w = np.empty(8)
        w[:4] = u
        w[4:] = v
        self.w = w
        self.u = w[:4]
        self.v = w[4:]
        self.height = float(height)
        self.speed = float(speed)

    def _accel(self, f: np.ndarray) -> np.ndarray:
        """[y'', theta''] of the current state and rail with the force f acting."""
        x = self._acc_in
        x[:4] = self.z
        x[4:12] = self.w
        x[12:] = f
        return self.acc.dot(x)

    def _read(self) -> SensorReading:
        accel = self._accel(self.f)
        self.reading = self.sensors.read(
            state=self.z, accel=accel, rail_u=self.u, car_height=self.height, car_speed=self.speed
        )
        return self.reading

    def _apply(self, command) -> np.ndarray:
        cmd = None if command is None else np.asarray(command, dtype=float).reshape(-1)
        # a sum of Python floats: any NaN or inf (or an absurd size) is not finite
        if cmd is None or cmd.shape != (4,) or not math.isfinite(sum(cmd.tolist())):
            self.missing += 1
            cmd = np.zeros(4)
        f = self.actuator.push(cmd)
        accel = self._accel(f)
        rd = self.reading
        self.rows.append((self.height, self.speed, self.w, f, cmd, self.z, accel, rd.ay, rd.atheta, rd.gap))
        return f

    def advance(self, command, *, u: np.ndarray, v: np.ndarray, height: float, speed: float) -> SensorReading:
        """Apply the answer to the last reading, step to the next sample (rail u, v there), read it."""
        if not self.started:
            msg = 'advance() before start()'
            raise RuntimeError(msg)
        f = self._apply(command)
        x = self._step_in
        x[:4] = self.z
        x[4:12] = self.w
        self._sample(u, v, height, speed)
        x[12:20] = self.w
        x[20:] = f
        self.z = self.step_matrix.dot(x)
        self.f = f
        return self._read()

    @property
    def force(self) -> np.ndarray:
        """The force [N] (4,) that acted on the car over the last step (zero before the first)."""
        return self.f.copy()

    def finish(self, command) -> None:
        """Apply the answer to the last reading (its row's force); the run is complete."""
        if not self.started:
            msg = 'finish() before start()'
            raise RuntimeError(msg)
        self._apply(command)

    def result(self) -> ActiveResult:
        """The rows of the run so far."""
        n = len(self.rows)
        cols = list(zip(*self.rows)) if n else [()] * 10

        def arr(i, width=None):
            if not n:
                return np.zeros((0,) if width is None else (0, width))
            return np.array(cols[i], dtype=float)

        return ActiveResult(
            t=np.arange(n) * self.dt,
            height=arr(0),
            speed=arr(1),
            u=arr(2, 8)[:, :4],
            v=arr(2, 8)[:, 4:],
            force=arr(3, 4),
            command=arr(4, 4),
            state=arr(5, 4),
            acceleration=arr(6, 2),
            measured_ay=arr(7),
            measured_atheta=arr(8),
            measured_gap=arr(9, 4),
            missing=self.missing,
        )


def simulate_active(
    car: CarParameters,
    *,
    rail: RailProfile,
    motion: ConstantSpeed | JerkLimitedTrip,
    controller: Callable[[SensorReading], np.ndarray] | None,
    dt: float = 1.0e-3,
    actuator: ActuatorModel | None = None,
    sensors: GuideSensorModel | None = None,
    start: str = 'equilibrium',
    duration: float | None = None,
) -> ActiveResult:
    """Ride ``motion`` over ``rail`` with the active guides answered by ``controller`` (a reading ->
    4 commands [N]; None: passive, zero commands). Starts in static equilibrium by default."""
    t, height, speed, _, u, v = trip_excitation(rail, motion, l1=car.l1, l2=car.l2, dt=dt, duration=duration)
    ride = ActiveRide(car, dt=dt, actuator=actuator, sensors=sensors, start=start)
    step = controller if controller is not None else (lambda reading: np.zeros(4))
    reading = ride.start(u=u[0], v=v[0], height=height[0], speed=speed[0])
    for n in range(1, t.size):
        reading = ride.advance(step(reading), u=u[n], v=v[n], height=height[n], speed=speed[n])
    ride.finish(step(reading))
    return ride.result()
