"""One ride at constant speed, passive and with a controller: ISO figures, forces, the trace.

The controller is designed from ``car`` (the nominal or identified car); the plant it rides is
``plant`` (by default the same car: give another one to test a mismatch). Both rides use the same
rail, the same start (static equilibrium on the shoes) and the same sensor-noise seed. Figures are
those of hsehv_analysis (ISO 18738-1): the Wd-weighted side-to-side acceleration of the mass centre
(:func:`hsehv_analysis.iso.weighting.apply_exact` over the whole ride), its maximum and A95
zero-crossing peak-to-peak (:func:`hsehv_analysis.iso.vibration.peak_to_peak`) over the constant-speed
part after ``settle_s`` seconds (the controller's estimator starting up; the same window for passive
and active), and the peak and rms force of each actuator over that window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hsehv_analysis.iso.vibration import peak_to_peak
from hsehv_analysis.iso.weighting import apply_exact
from hsehv_sim.active.actuator import (
    DEFAULT_BANDWIDTH_HZ,
    DEFAULT_DELAY_S,
    DEFAULT_FORCE_LIMIT,
    ActuatorModel,
)
from hsehv_sim.active.plant import ActiveResult, simulate_active
from hsehv_sim.active.sensors import (
    DEFAULT_ATHETA_NOISE,
    DEFAULT_AY_NOISE,
    DEFAULT_GAP_NOISE,
    GuideSensorModel,
)
from hsehv_sim.car import CarParameters
from hsehv_sim.motion import ConstantSpeed
from hsehv_sim.rail import GuideRailProfile, JointProfile, RailProfile, RandomProfile, SineProfile

from .controllers import make_controller
from .errors import ControllerError
from .railmap import RailMap

RAILS = ('guide_rail', 'sine', 'random', 'joints')
"""Rails of ``--rail``: ``guide_rail`` is the realistic rail of the ride case."""
RIDE_CASE_RAIL = {
    'roughness_scale': 0.1,
    'joint_rms': 1.0e-4,
    'joint_spacing': 5.0,
    'offset_section': 100.0,
    'section_offset': 1.0e-3,
}
"""The ride case's guide rail (src/hsehv_bringup/config/study.yaml ``ride``): FRA class 6 alignment
PSD x 0.1, joints every 5 m with 0.1 mm rms steps, the section from 100 m set 1 mm off line (for a
ride shorter than 200 m: the section from the joint nearest mid-travel)."""
DEFAULT_SETTLE_S = 1.0
"""Start of the figures' window after the start of the ride [s]."""
MAP_SEED_OFFSET = 1000
"""The earlier ride a map is built from has the sensor-noise seed ``sensor_seed + MAP_SEED_OFFSET``."""
TRACE_COLUMNS = (
    ['t_s']
    + [f'u{i}_m' for i in range(4)]
    + [f'v{i}_m_s' for i in range(4)]
    + [f'f{i}_n' for i in range(4)]
    + ['y_m', 'yd_m_s', 'theta_rad', 'thetad_rad_s', 'ay_m_s2']
)
"""Columns of ``--trace`` (issue 18), SI."""


def make_rail(kind: str, *, seed: int, travel: float) -> RailProfile:
    """The rail ``kind`` (:data:`RAILS`) for a ride over ``travel`` metres, seeded by ``seed``."""
    if kind == 'guide_rail':
        c = RIDE_CASE_RAIL
        # the ride case's section from 100 m; a shorter ride gets it at the joint nearest mid-travel
        at = c['offset_section']
        if at > 0.5 * travel:
            at = c['joint_spacing'] * max(1, round(0.5 * travel / c['joint_spacing']))
        sections = (at,) if at < travel else ()
        return GuideRailProfile(
            roughness_scale=c['roughness_scale'],
            joint_rms=c['joint_rms'],
            joint_spacing=c['joint_spacing'],
            offset_sections=sections,
            section_offset=c['section_offset'],
            seed=int(seed),
            length=float(travel) + 60.0,
        )
    if kind == 'sine':
        return SineProfile(amplitude_left=1.0e-3, wavelength=5.0)
    if kind == 'random':
        return RandomProfile(seed=int(seed))
    if kind == 'joints':
        return JointProfile()
    msg = f'unknown rail {kind!r} ({", ".join(RAILS)})'
    raise ControllerError(msg)


@dataclass
class RideFigures:
    """ISO figures and forces of one ride over the window (SI)."""

    a95: float
    """A95 of the Wd-weighted side-to-side acceleration [m/s^2]."""
    max_pkpk: float
    """Its maximum peak-to-peak [m/s^2]."""
    cycles: int
    """Peak-to-peak values counted [1]."""
    force_peak: np.ndarray
    """Peak |force| of each actuator [N], (4,)."""
    force_rms: np.ndarray
    """Rms force of each actuator [N], (4,)."""
    command_peak: float
    """Peak |command| over all actuators [N]."""

    def as_dict(self) -> dict:
        return {
            'a95_m_s2': self.a95,
            'max_pkpk_m_s2': self.max_pkpk,
            'cycles': self.cycles,
            'force_peak_n': self.force_peak.tolist(),
            'force_rms_n': self.force_rms.tolist(),
            'command_peak_n': self.command_peak,
        }


def ride_figures(result: ActiveResult, *, settle_s: float = DEFAULT_SETTLE_S) -> RideFigures:
    """Figures of a ride (:class:`hsehv_sim.active.plant.ActiveResult`) after ``settle_s`` seconds."""
    dt = float(result.t[1] - result.t[0])
    fs = 1.0 / dt
    k = int(round(settle_s / dt))
    if result.t.size - k < int(2.0 * fs):
        msg = f'the ride is too short: less than 2 s after the {settle_s:g} s settling time'
        raise ControllerError(msg)
    weighted = apply_exact(result.ay, fs, 'Wd')[k:]
    pp = peak_to_peak(weighted, fs)
    f = result.force[k:]
    return RideFigures(
        a95=pp.a95,
        max_pkpk=pp.max_pkpk,
        cycles=pp.n,
        force_peak=np.max(np.abs(f), axis=0),
        force_rms=np.sqrt(np.mean(f * f, axis=0)),
        command_peak=float(np.max(np.abs(result.command[k:]))),
    )


@dataclass
class Evaluation:
    """Passive and active rides of one evaluation."""

    controller: str
    options: dict
    passive: RideFigures
    active: RideFigures
    passive_ride: ActiveResult
    active_ride: ActiveResult
    rail_map: RailMap | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def a95_reduction(self) -> float:
        """1 - active A95 / passive A95 [1]."""
        return 1.0 - self.active.a95 / self.passive.a95

    @property
    def pkpk_reduction(self) -> float:
        """1 - active max pk-pk / passive max pk-pk [1]."""
        return 1.0 - self.active.max_pkpk / self.passive.max_pkpk


def evaluate(
    *,
    car: CarParameters,
    plant: CarParameters | None = None,
    controller: str = 'lqr',
    options: dict | None = None,
    rail: RailProfile,
    speed: float,
    travel: float,
    force_limit: float = DEFAULT_FORCE_LIMIT,
    delay_s: float = DEFAULT_DELAY_S,
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
    dt: float = 1.0e-3,
    ay_noise: float = DEFAULT_AY_NOISE,
    atheta_noise: float = DEFAULT_ATHETA_NOISE,
    gap_noise: float = DEFAULT_GAP_NOISE,
    sensor_seed: int = 0,
    rail_map: RailMap | None = None,
    settle_s: float = DEFAULT_SETTLE_S,
    passive: ActiveResult | None = None,
) -> Evaluation:
    """Ride ``plant`` (default ``car``) at constant ``speed`` [m/s] over ``travel`` [m] of ``rail``,
    passive and with ``controller`` designed for ``car``; the actuator and sensors as given.

    A map controller without ``rail_map`` gets one built from an earlier passive ride of the plant
    over the same rail, measured by its sensors (noise seed ``sensor_seed + MAP_SEED_OFFSET``).
    ``passive`` reuses a passive ride already made with the same arguments.
    """
    plant = plant or car
    for name, value in (('speed', speed), ('travel', travel), ('dt', dt)):
        if not math.isfinite(value) or value == 0.0 or (name != 'speed' and value < 0.0):
            msg = f'{name} must be finite and {"non-zero" if name == "speed" else "> 0"}, got {value!r}'
            raise ControllerError(msg)
    start = plant.l2 if speed > 0 else plant.l2 + travel
    motion = ConstantSpeed(speed=float(speed), duration=float(travel) / abs(speed), start_height=start)

    def ride(step, seed):
        return simulate_active(
            plant,
            rail=rail,
            motion=motion,
            controller=step,
            dt=dt,
            actuator=ActuatorModel(
                dt=dt, delay_s=delay_s, bandwidth_hz=bandwidth_hz, force_limit=force_limit
            ),
            sensors=GuideSensorModel(
                car=plant, dt=dt, ay_noise=ay_noise, atheta_noise=atheta_noise, gap_noise=gap_noise, seed=seed
            ),
        )

    notes = []
    if controller in ('map', 'lqr_map') and rail_map is None:
        earlier = ride(None, sensor_seed + MAP_SEED_OFFSET)
        rail_map = RailMap.from_ride(
            dt=dt,
            height=earlier.height,
            ay=earlier.measured_ay,
            atheta=earlier.measured_atheta,
            gap=earlier.measured_gap,
            l1=car.l1,
            l2=car.l2,
            source='earlier passive ride',
        )
        notes.append(
            'rail map built from an earlier passive ride of the plant over the same rail, '
            f'measured by its sensors (noise seed {sensor_seed + MAP_SEED_OFFSET})'
        )
    opts = dict(options or {})
    if controller in ('lqr', 'map', 'lqr_map'):  # the actuator the design assumes: the one given
        opts.setdefault('delay_s', float(delay_s))
        opts.setdefault('bandwidth_hz', float(bandwidth_hz))
    if controller in ('lqr', 'lqr_map'):
        opts.setdefault('speed', abs(float(speed)))
    ctl = make_controller(
        controller, car=car, dt=dt, force_limit=force_limit, options=opts, rail_map=rail_map
    )
    if passive is None:
        passive = ride(None, sensor_seed)
    active = passive if controller == 'none' else ride(ctl.step, sensor_seed)
    return Evaluation(
        controller=controller,
        options=dict(ctl.options),
        passive=ride_figures(passive, settle_s=settle_s),
        active=ride_figures(active, settle_s=settle_s),
        passive_ride=passive,
        active_ride=active,
        rail_map=rail_map,
        notes=notes,
    )


def trace_rows(result: ActiveResult) -> np.ndarray:
    """The trace of a ride, one row per sample, columns :data:`TRACE_COLUMNS`."""
    state = result.state[:, [0, 2, 1, 3]]  # the plant's [y, theta, y', theta'] in the columns' order
    return np.column_stack([result.t, result.u, result.v, result.force, state, result.ay])


def write_trace(path: str | Path, result: ActiveResult) -> Path:
    """Write the trace CSV (header :data:`TRACE_COLUMNS`, full precision)."""
    path = Path(path)
    np.savetxt(
        path, trace_rows(result), delimiter=',', header=','.join(TRACE_COLUMNS), comments='', fmt='%.17g'
    )
    return path
