"""Active guide controllers: each designs itself from the car it is given and answers one sensor
reading with four shoe forces.

Names (:func:`make_controller`):

- ``none``: passive, every force 0.
- ``skyhook``: a skyhook damper at each shoe, ``f_i = -gain * v_i`` on the shoe's absolute velocity
  estimated from the accelerometers (leaky integration of ay and atheta, i.e. a first-order
  high-pass at ``highpass_hz``).
- ``lqr``: LQG. A steady-state discrete Kalman filter on the model of the car it is given (m, J, k,
  c, l1, l2), the rail at each shoe as a disturbance state (a rail-rate shaping filter with the
  corner ``Omega_c v`` of the FRA alignment spectrum, plus a slow leak), the sensors' noise as
  measurement noise; an LQR on the same model with the actuator (delay, first-order lag) in it,
  weighting the mass centre's side-to-side and rotational acceleration, the shoe deflections (gap)
  and the commands. scipy.signal.cont2discrete and scipy.linalg.solve_discrete_are.
- ``map``: rail-map feedforward: the spring and damper forces the mapped rail would put on the car,
  cancelled, looked ahead by the actuator's delay and lag (``preview_s``).
- ``lqr_map``: both: the LQG works on the gaps minus the mapped rail, the feedforward cancels the
  mapped rail.

A controller sees its :class:`~hsehv_sim.active.sensors.SensorReading` only: never the rail, the plant's
true state or car, or the future (the map is an earlier ride's measurement, by height).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from hsehv_core.units import MG
from hsehv_sim.active.actuator import DEFAULT_BANDWIDTH_HZ, DEFAULT_DELAY_S
from hsehv_sim.active.sensors import (
    DEFAULT_ATHETA_NOISE,
    DEFAULT_AY_NOISE,
    DEFAULT_GAP_NOISE,
    SensorReading,
    shoe_offsets,
)
from hsehv_sim.car import KLK2_RATED_SPEED, CarParameters
from hsehv_sim.rail import FRA_CLASS6_ALIGNMENT, FRA_CLASS6_CUTOFF, FRA_K_FACTOR
from hsehv_sim.statespace import CarSystem

from .errors import ControllerError
from .railmap import RailMap

__all__ = ['CONTROLLERS', 'Controller', 'ControllerError', 'SensorReading', 'make_controller']

CONTROLLERS = ('none', 'skyhook', 'lqr', 'map', 'lqr_map')
"""Controller names, in order of the figures."""


def _no_map(name: str) -> ControllerError:
    """The error of a map controller given no rail map."""
    return ControllerError(
        f'{name}: needs a rail map from an earlier ride (--rail-map FILE; the node: its rail_map parameter)'
    )


class Controller:
    """Base: ``reset()`` for a new run, ``step(reading) -> forces (4,) [N]`` within +-force_limit."""

    name = 'none'
    defaults: dict[str, float] = {}
    """The tunable options and their default values."""

    def __init__(
        self,
        *,
        car: CarParameters,
        dt: float,
        force_limit: float,
        options: Mapping[str, float] | None = None,
        rail_map: RailMap | None = None,
    ) -> None:
        if not isinstance(car, CarParameters):
            msg = f'{self.name}: a CarParameters car is needed, got {type(car).__name__}'
            raise ControllerError(msg)
        for what, value in (('dt', dt), ('force_limit', force_limit)):
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0.0:
                msg = f'{self.name}: {what} must be > 0, got {value!r}'
                raise ControllerError(msg)
        self.car = car
        self.dt = float(dt)
        self.force_limit = float(force_limit)
        opts = dict(self.defaults)
        for key, value in (options or {}).items():
            if key not in self.defaults:
                known = ', '.join(sorted(self.defaults)) or 'none'
                msg = f'{self.name}: unknown option {key!r} (options: {known})'
                raise ControllerError(msg)
            try:
                value = float(value)
            except (TypeError, ValueError):
                msg = f'{self.name}: option {key} must be a number, got {value!r}'
                raise ControllerError(msg) from None
            automatic = self.defaults[key] < 0.0  # -1: worked out by the design
            if not math.isfinite(value) or (value < 0.0 and not (automatic and value == self.defaults[key])):
                also = f' (or {self.defaults[key]:g}: automatic)' if automatic else ''
                msg = f'{self.name}: option {key} must be finite and >= 0{also}, got {value!r}'
                raise ControllerError(msg)
            opts[key] = value
        self.options = opts
        self.rail_map = rail_map
        self.offsets = shoe_offsets(car)
        self.design()
        self.reset()

    def design(self) -> None:
        """Compute the gains from ``car`` and ``options`` (raise ControllerError if impossible)."""

    def reset(self) -> None:
        """Start a new run."""

    def step(self, reading: SensorReading) -> np.ndarray:
        """Forces at shoes 1-4 [N] for this reading."""
        return np.zeros(4)

    def clip(self, f: np.ndarray) -> np.ndarray:
        lim = self.force_limit
        return np.minimum(np.maximum(f, -lim), lim)


class Passive(Controller):
    """No force: the passive guide."""

    name = 'none'


def spread(car: CarParameters) -> np.ndarray:
    """(4, 2) least-norm map from generalised forces [Q_y, Q_theta] to shoe forces (pinv of eq 9's B)."""
    return np.linalg.pinv(CarSystem(car).rf[2:, :] * np.array([[car.total_mass], [car.J]]))


class Skyhook(Controller):
    """A skyhook damper at each shoe on the absolute velocity from the accelerometers."""

    name = 'skyhook'
    defaults = {'gain': -1.0, 'highpass_hz': 0.1}
    """``gain``: skyhook damping per shoe [N s/m] (-1: 0.7 of critical on the car's
    translation, 0.7 sqrt(k m)); ``highpass_hz``: corner of the leaky integration [Hz]."""

    def design(self) -> None:
        car = self.car
        gain = self.options['gain']
        if gain < 0.0:
            gain = 0.7 * math.sqrt(car.k * car.total_mass)
            self.options['gain'] = gain
        self.gain = gain
        self.leak = math.exp(-2.0 * math.pi * self.options['highpass_hz'] * self.dt)

    def reset(self) -> None:
        self.vel = np.zeros(2)

    def step(self, reading: SensorReading) -> np.ndarray:
        acc = np.array([reading.ay, reading.atheta], dtype=float)
        if not np.all(np.isfinite(acc)):  # a bad sample: coast on the estimate
            acc = np.zeros(2)
        self.vel = self.leak * self.vel + self.dt * acc
        v_shoe = self.vel[0] - self.offsets * self.vel[1]
        return self.clip(-self.gain * v_shoe)


class MapFeedforward(Controller):
    """Cancel the spring and damper forces of the mapped rail, looked ahead by ``preview_s``."""

    name = 'map'
    defaults = {
        'preview_s': -1.0,
        'map_gain': 1.0,
        'delay_s': DEFAULT_DELAY_S,
        'bandwidth_hz': DEFAULT_BANDWIDTH_HZ,
    }
    """``preview_s``: look-ahead [s] (-1: the actuator's delay plus its lag's time constant);
    ``map_gain``: fraction of the mapped force cancelled [1]; ``delay_s`` [s] and ``bandwidth_hz``
    [Hz]: the actuator assumed."""

    def design(self) -> None:
        if self.rail_map is None:
            raise _no_map(self.name)
        if self.options['preview_s'] < 0.0:
            if self.options['bandwidth_hz'] <= 0.0:
                raise ControllerError(f'{self.name}: bandwidth_hz must be > 0')
            self.options['preview_s'] = self.options['delay_s'] + 1.0 / (
                2.0 * math.pi * self.options['bandwidth_hz']
            )

    def feedforward(self, reading: SensorReading) -> np.ndarray:
        h = reading.car_height + reading.car_speed * self.options['preview_s']
        u, v = self.rail_map.at_rate(h, reading.car_speed)
        return -self.options['map_gain'] * (self.car.k * u + self.car.c * v)

    def step(self, reading: SensorReading) -> np.ndarray:
        f = self.feedforward(reading)
        return self.clip(f) if np.all(np.isfinite(f)) else np.zeros(4)


class LQG(Controller):
    """LQG on the given car with the rail as a disturbance and the actuator in the design model."""

    name = 'lqr'
    defaults = {
        'accel_weight': 1.0,
        'rot_weight': 0.3,
        'gap_weight': 0.02,
        'force_weight': 0.002,
        'speed': KLK2_RATED_SPEED,
        'rail_noise': 1.0,
        'model_noise': 0.05,
        'disturbance_noise': 0.5,
        'leak_hz': 0.05,
        'delay_s': DEFAULT_DELAY_S,
        'bandwidth_hz': DEFAULT_BANDWIDTH_HZ,
        'ay_noise': DEFAULT_AY_NOISE,
        'atheta_noise': DEFAULT_ATHETA_NOISE,
        'gap_noise': DEFAULT_GAP_NOISE,
    }
    """Weights (per sample): ``accel_weight`` on (y'' / 1 mg)^2, ``rot_weight`` on (1 m theta'' / 1 mg)^2,
    ``gap_weight`` on (gap / 1 mm)^2 per shoe, ``force_weight`` on (command / 100 N)^2 per shoe.
    Model: ``speed`` [m/s] of the rail model, ``rail_noise`` [1] scales its FRA-class-6 rate intensity,
    ``model_noise`` [m/s^2 rms per sqrt(s)] is process noise on the car's accelerations,
    ``disturbance_noise`` [m/s^3 rms per sqrt(s)] drives the unknown-force states (model error),
    ``leak_hz`` the rail and force states' leak [Hz]; ``delay_s`` and ``bandwidth_hz`` the actuator
    assumed; ``*_noise`` the sensors' rms assumed."""

    uses_map = False

    def design(self) -> None:
        from scipy import linalg, signal

        o = self.options
        car = self.car
        if o['speed'] <= 0.0 or o['bandwidth_hz'] <= 0.0:
            msg = f'{self.name}: speed and bandwidth_hz must be > 0'
            raise ControllerError(msg)
        if self.uses_map and self.rail_map is None:
            raise _no_map(self.name)
        sys_ = CarSystem(car)
        h = sys_.h
        leak = 2.0 * math.pi * o['leak_hz']
        corner = FRA_CLASS6_CUTOFF * o['speed']  # rad/s: the rail rate's first-order corner
        # continuous states: [y, theta, y', theta', u1..u4, s1..s4, d_y, d_theta]; u' = -leak u + s;
        # s' = -corner s + w; d: unknown generalised accelerations (model error: the plant is not the
        # car designed for), d' = -leak d + w_d, so that the filter explains a mismatch by a force
        # instead of by a wrong state, and the regulator compensates it
        n = 14
        a = np.zeros((n, n))
        a[:4, :4] = h
        # rail load: B (k u + c u') with u' = -leak u + s
        a[:4, 4:8] = sys_.rd[:, :] - leak * sys_.rv
        a[:4, 8:12] = sys_.rv
        a[4:8, 4:8] = -leak * np.eye(4)
        a[4:8, 8:12] = np.eye(4)
        a[8:12, 8:12] = -corner * np.eye(4)
        a[2, 12] = 1.0
        a[3, 13] = 1.0
        a[12:14, 12:14] = -leak * np.eye(2)
        b = np.zeros((n, 4))
        b[:4, :] = sys_.rf
        try:
            phi, gam, *_ = signal.cont2discrete((a, b, np.eye(n), np.zeros((n, 4))), self.dt, method='zoh')
        except (ValueError, np.linalg.LinAlgError) as exc:
            msg = f'{self.name}: cannot discretise the model: {exc}'
            raise ControllerError(msg) from None
        # measurements: ay, atheta (with the force acting before the sample), gaps = u - (y - p theta)
        cm = np.zeros((6, n))
        cm[:2, :] = a[2:4, :]
        cm[2:, 4:8] = np.eye(4)
        cm[2:, 0] = -1.0
        cm[2:, 1] = self.offsets
        dm = np.zeros((6, 4))
        dm[:2, :] = sys_.rf[2:, :]
        # Kalman filter (steady state) on the car and rail states, the force a known input
        w_rail = (
            FRA_K_FACTOR * FRA_CLASS6_ALIGNMENT * FRA_CLASS6_CUTOFF**2 * o['speed'] ** 3 * o['rail_noise']
        )
        qn = np.zeros((n, n))
        qn[8:12, 8:12] = w_rail * self.dt * np.eye(4)
        qn[2, 2] = (o['model_noise'] ** 2) * self.dt
        qn[3, 3] = (o['model_noise'] / max(car.l1, car.l2)) ** 2 * self.dt
        lever = max(car.l1, car.l2)
        qn[12, 12] = o['disturbance_noise'] ** 2 * self.dt
        qn[13, 13] = (o['disturbance_noise'] / lever) ** 2 * self.dt
        qn[:4, :4] += 1e-16 * np.eye(4)
        rn = np.diag(
            [max(o['ay_noise'], 1e-6) ** 2, max(o['atheta_noise'], 1e-6) ** 2]
            + [max(o['gap_noise'], 1e-9) ** 2] * 4
        )
        try:
            p = linalg.solve_discrete_are(phi.T, cm.T, qn, rn)
            kal = p @ cm.T @ np.linalg.inv(cm @ p @ cm.T + rn)
        except (ValueError, np.linalg.LinAlgError) as exc:
            msg = f'{self.name}: no Kalman filter for this car: {exc}'
            raise ControllerError(msg) from None
        # augmented state for the LQR: [x (12), f_prev (4), c[n-1] .. c[n-d] (4 d)]
        d = int(round(o['delay_s'] / self.dt))
        pole = math.exp(-2.0 * math.pi * o['bandwidth_hz'] * self.dt)
        na = n + 4 + 4 * d
        aa = np.zeros((na, na))
        ba = np.zeros((na, 4))
        # f_n = pole f_prev + (1 - pole) c[n - d]
        fsel = np.zeros((4, na))
        fsel[:, n : n + 4] = pole * np.eye(4)
        fin = np.zeros((4, 4))
        if d:
            fsel[:, n + 4 * d : n + 4 * d + 4] += (1.0 - pole) * np.eye(4)
        else:
            fin = (1.0 - pole) * np.eye(4)
        aa[:n, :n] = phi
        aa[:n, :] += gam @ fsel
        ba[:n, :] = gam @ fin
        aa[n : n + 4, :] = fsel
        ba[n : n + 4, :] = fin
        if d:
            # delay line: slot j holds c[n-1-j]; slot 0 takes the command, slot j the old slot j-1
            ba[n + 4 : n + 8, :] = np.eye(4)
            for j in range(1, d):
                aa[n + 4 + 4 * j : n + 8 + 4 * j, n + 4 * j : n + 4 * j + 4] = np.eye(4)
        # cost: accelerations (left limit, with f_prev), gaps, commands
        cz = np.zeros((2 + 4, na))
        cz[:2, :n] = cm[:2, :]
        cz[:2, n : n + 4] = dm[:2, :]
        cz[0, :] /= MG
        cz[1, :] *= 1.0 / MG  # 1 m lever
        cz[2:, :n] = cm[2:, :] / 1.0e-3
        wz = np.diag([o['accel_weight'], o['rot_weight']] + [o['gap_weight']] * 4)
        qc = cz.T @ wz @ cz
        rc = (o['force_weight'] + 1e-12) / 100.0**2 * np.eye(4)
        try:
            s = linalg.solve_discrete_are(aa, ba, qc, rc)
            gain = np.linalg.solve(rc + ba.T @ s @ ba, ba.T @ s @ aa)
        except (ValueError, np.linalg.LinAlgError) as exc:
            msg = f'{self.name}: no LQR for this car and these weights: {exc}'
            raise ControllerError(msg) from None
        if not (np.all(np.isfinite(gain)) and np.all(np.isfinite(kal))):
            msg = f'{self.name}: the design gave non-finite gains'
            raise ControllerError(msg)
        rho_c = float(np.max(np.abs(np.linalg.eigvals(aa - ba @ gain))))
        rho_e = float(np.max(np.abs(np.linalg.eigvals((np.eye(n) - kal @ cm) @ phi))))
        if rho_c >= 1.0 or rho_e >= 1.0:
            msg = (
                f'{self.name}: unstable design (closed-loop spectral radius {rho_c:.6f}, '
                f'estimator {rho_e:.6f})'
            )
            raise ControllerError(msg)
        self.spectral_radius = max(rho_c, rho_e)
        self.cm, self.dm, self.kal = cm, dm, kal
        # the whole controller on the augmented state X = [x, f_prev, delay line]: measurement
        # update X += K_aug (meas - H_aug X), command -gain X, prediction X = aa X + ba c
        self.h_aug = np.zeros((6, na))
        self.h_aug[:, :n] = cm
        self.h_aug[:, n : n + 4] = dm
        self.k_aug = np.zeros((na, 6))
        self.k_aug[:n, :] = kal
        self.gain = gain
        self.aa, self.ba = aa, ba
        self.delay = d
        self.n = n
        self.na = na
        # one sample as one product: with xf = (I - K_aug H_aug) X + K_aug meas, fb = -gain xf and
        # X' = aa xf + ba fb, [fb; X'] = step_matrix [X; meas] (a command clipped adds ba (clip - fb))
        update = np.hstack([np.eye(na) - self.k_aug @ self.h_aug, self.k_aug])
        self.step_matrix = np.vstack([-gain, aa - ba @ gain]) @ update
        self.buffer = np.zeros(na + 6)  # [X; meas] of the sample
        if self.uses_map:
            MapFeedforward.design(self)

    def reset(self) -> None:
        self.x = np.zeros(self.na)  # prediction X[n | n-1]
        self.started = False

    def step(self, reading: SensorReading) -> np.ndarray:
        gap = np.asarray(reading.gap, dtype=float)
        ff = None
        if self.uses_map:
            gap = gap - self.rail_map.at(reading.car_height)
            ff = MapFeedforward.feedforward(self, reading)
        na = self.na
        v = self.buffer
        v[:na] = self.x
        v[na] = reading.ay
        v[na + 1] = reading.atheta
        v[na + 2 :] = gap
        meas = v[na:]
        # sums of Python floats: NaN or inf anywhere (or an absurd size) is not finite; ndarray.dot and
        # tolist, not @ and reductions, which cost several times more on arrays this small
        if not math.isfinite(sum(meas.tolist())) or (ff is not None and not math.isfinite(sum(ff.tolist()))):
            # a bad sample (a sensor or the drive out): predict without it, no feedforward
            meas[:] = self.h_aug.dot(self.x)
            ff = None if ff is None else np.zeros(4)
        elif not self.started:
            # first sample: start the estimate from the gaps (rail at the shoes, car centred)
            v[4:8] = gap
            self.started = True
        out = self.step_matrix.dot(v)
        fb = out[:4]
        self.x = out[4:]
        lim = self.force_limit
        command = fb.tolist()
        if max(command) > lim or min(command) < -lim:
            # the model's input is the feedback part, clipped (the feedforward cancels the mapped
            # rail, which is not in the model)
            clipped = self.clip(fb)
            self.x += self.ba.dot(clipped - fb)
            fb = clipped
        return fb if ff is None else self.clip(fb + ff)


class LQGMap(LQG):
    """LQG on the gaps minus the mapped rail, plus the map's feedforward."""

    name = 'lqr_map'
    defaults = dict(LQG.defaults, preview_s=-1.0, map_gain=1.0)
    uses_map = True

    def feedforward(self, reading):
        return MapFeedforward.feedforward(self, reading)


_CLASSES = {'none': Passive, 'skyhook': Skyhook, 'lqr': LQG, 'map': MapFeedforward, 'lqr_map': LQGMap}


def make_controller(
    name: str,
    *,
    car: CarParameters,
    dt: float,
    force_limit: float,
    options: Mapping[str, float] | None = None,
    rail_map: RailMap | None = None,
) -> Controller:
    """The controller ``name`` (:data:`CONTROLLERS`) designed for ``car`` at sample period ``dt`` [s]
    with commands within ``+-force_limit`` [N]; ControllerError (one line) if it cannot be made."""
    cls = _CLASSES.get(name)
    if cls is None:
        msg = f'unknown controller {name!r} ({", ".join(CONTROLLERS)})'
        raise ControllerError(msg)
    return cls(car=car, dt=dt, force_limit=force_limit, options=options, rail_map=rail_map)
