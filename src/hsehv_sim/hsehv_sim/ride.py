"""A measured ride, simulated: a whole trip of the 2-DOF model recorded as an instrument would.

The car runs a jerk-limited trip (:mod:`hsehv_sim.motion`) over any rail profile
(:mod:`hsehv_sim.rail`, e.g. :class:`~hsehv_sim.rail.GuideRailProfile`); the model is integrated at
``oversample`` times the instrument's rate, low-pass filtered and decimated to ``sample_rate`` (a
zero-phase FIR anti-alias filter, as an instrument's digital filter), and white Gaussian sensor noise
of ``noise_rms`` is added to each axis. Axes follow ISO 18738-1: y = side to side (the model's
horizontal axis), z = vertical (the trip's acceleration, gravity removed), x = front to back (not
modelled: sensor noise only). ROS-free; ``hsehv_analysis.recordings.simride`` turns a
ride into a recording and writes it as a bag or CSV (this package does not import the analysis).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hsehv_core.units import G

from .car import CarParameters
from .errors import InvalidParameterError
from .motion import ConstantSpeed, JerkLimitedTrip
from .rail import RailProfile
from .trip import simulate_trip

DEFAULT_NOISE_RMS = 0.5e-3 * G
"""Default sensor noise, 0.5 mg rms per axis [m/s^2]."""


@dataclass
class MeasuredRide:
    """The recording of a simulated ride and the truth behind it."""

    t: np.ndarray
    """Sample times from the start of the recording [s], (N,)."""
    x: np.ndarray
    """Front-back acceleration [m/s^2] (sensor noise only: the model is planar), (N,)."""
    y: np.ndarray
    """Side-to-side acceleration at the sensor, with noise [m/s^2], (N,)."""
    z: np.ndarray
    """Vertical acceleration, gravity removed, with noise [m/s^2], (N,)."""
    sample_rate: float
    """Instrument sample rate [Hz]."""
    height: np.ndarray
    """True mass-centre height at each sample [m], (N,)."""
    speed: np.ndarray
    """True vertical speed at each sample [m/s], (N,)."""
    y_clean: np.ndarray
    """Side-to-side acceleration before the noise was added [m/s^2], (N,)."""
    car: CarParameters
    rail: RailProfile
    motion: ConstantSpeed | JerkLimitedTrip
    point: float
    """Sensor height above the car's mass centre [m]."""
    noise_rms: float
    """Rms sensor noise added to each axis [m/s^2]."""
    notes: list[str] = field(default_factory=list)
    parts: list[MeasuredRide] = field(default_factory=list)
    """The rides a joined recording is made of (:func:`join_rides`), in order."""
    offsets: list[float] = field(default_factory=list)
    """Start time of each part in this recording [s]."""

    def joint_crossings(self, min_step: float = 0.0) -> list[dict[str, float | str]]:
        """When each shoe crosses a rail joint whose step (either rail) is at least ``min_step`` [m]:
        dicts of ``t_s``, ``centre_height_m`` (mass centre then), ``travelled_m`` (from the start),
        ``joint_height_m``, ``shoe`` ('upper' or 'lower'), ``step_left_m``, ``step_right_m``, in time
        order. Empty if the rail has no joints (no ``joints`` method). For a joined recording, every
        part's crossings with its time offset (``travelled_m`` from that part's start)."""
        if self.parts:
            out = []
            for part, offset in zip(self.parts, self.offsets):
                out += [dict(c, t_s=c['t_s'] + offset) for c in part.joint_crossings(min_step)]
            return out
        if not hasattr(self.rail, 'joints'):
            return []
        lo, hi = float(np.min(self.height)), float(np.max(self.height))
        heights, steps = self.rail.joints(lo - self.car.l2 - 1.0, hi + self.car.l1 + 1.0)
        moving = np.abs(self.speed) > 0.0
        h_move, t_move = self.height[moving], self.t[moving]
        order = np.argsort(h_move)
        out = []
        for jh, st in zip(heights, steps):
            if max(abs(st[0]), abs(st[1])) < min_step:
                continue
            for shoe, centre in (('upper', jh - self.car.l1), ('lower', jh + self.car.l2)):
                if not lo < centre < hi:
                    continue
                t = float(np.interp(centre, h_move[order], t_move[order]))
                out.append(
                    {
                        't_s': t,
                        'centre_height_m': float(centre),
                        'travelled_m': abs(float(centre) - float(self.height[0])),
                        'joint_height_m': float(jh),
                        'shoe': shoe,
                        'step_left_m': float(st[0]),
                        'step_right_m': float(st[1]),
                    }
                )
        return sorted(out, key=lambda d: d['t_s'])


def simulate_ride(
    car: CarParameters,
    *,
    rail: RailProfile,
    motion: ConstantSpeed | JerkLimitedTrip,
    sample_rate: float = 256.0,
    oversample: int = 4,
    noise_rms: float = DEFAULT_NOISE_RMS,
    point: float = 0.0,
    seed: int = 0,
) -> MeasuredRide:
    """Simulate a whole trip and record it as an instrument at ``sample_rate`` Hz would.

    The model is integrated every ``1 / (sample_rate * oversample)`` s from static equilibrium on
    its shoes; ``seed`` seeds the sensor noise only (the rail has its own seed).
    """
    from scipy import signal

    if not np.isfinite(sample_rate) or sample_rate <= 0.0:
        raise InvalidParameterError(f'sample_rate must be > 0, got {sample_rate!r}')
    if int(oversample) != oversample or oversample < 1:
        raise InvalidParameterError(f'oversample must be a whole number >= 1, got {oversample!r}')
    if not np.isfinite(noise_rms) or noise_rms < 0.0:
        raise InvalidParameterError(f'noise_rms must be >= 0, got {noise_rms!r}')
    oversample = int(oversample)
    dt = 1.0 / (sample_rate * oversample)
    trip = simulate_trip(car, rail=rail, motion=motion, dt=dt, point=point)
    n_out = (trip.t.size - 1) // oversample + 1

    def down(a: np.ndarray) -> np.ndarray:
        if oversample == 1:
            return np.asarray(a, float)
        out = signal.decimate(np.asarray(a, float), oversample, ftype='fir', zero_phase=True)
        return out[:n_out]

    y = down(trip.floor_acceleration)
    z = down(trip.vertical_acceleration)
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, noise_rms, size=(3, n_out)) if noise_rms > 0.0 else np.zeros((3, n_out))
    return MeasuredRide(
        t=np.arange(n_out) / sample_rate,
        x=noise[0],
        y=y + noise[1],
        z=z + noise[2],
        sample_rate=float(sample_rate),
        height=trip.height[::oversample][:n_out],
        speed=trip.speed[::oversample][:n_out],
        y_clean=y,
        car=car,
        rail=rail,
        motion=motion,
        point=float(point),
        noise_rms=float(noise_rms),
        notes=[
            (
                f'integrated every {dt:g} s, FIR anti-alias filter and decimation by {oversample}, '
                f'white sensor noise {noise_rms:g} m/s^2 rms per axis; x is noise only (planar model)'
            )
        ],
    )


def join_rides(rides: list[MeasuredRide], gap: float = 0.0) -> MeasuredRide:
    """One recording of several rides of the same car and rail, one after the other (``gap`` s of
    sensor noise between them), as an instrument left recording over several trips."""
    if not rides:
        raise InvalidParameterError('join_rides needs at least one ride')
    fs = rides[0].sample_rate
    if any(r.sample_rate != fs for r in rides):
        raise InvalidParameterError('rides to join must have the same sample rate')
    if not np.isfinite(gap) or gap < 0.0:
        raise InvalidParameterError(f'gap must be >= 0, got {gap!r}')
    rng = np.random.default_rng(len(rides))
    n_gap = round(gap * fs)
    cols = {k: [] for k in ('x', 'y', 'z', 'height', 'speed', 'y_clean')}
    offsets = []
    count = 0
    for i, r in enumerate(rides):
        if i and n_gap:
            noise = rng.normal(0.0, r.noise_rms, size=(3, n_gap)) if r.noise_rms > 0 else np.zeros((3, n_gap))
            for k, v in zip(('x', 'y', 'z'), noise):
                cols[k].append(v)
            cols['height'].append(np.full(n_gap, rides[i - 1].height[-1]))
            cols['speed'].append(np.zeros(n_gap))
            cols['y_clean'].append(np.zeros(n_gap))
            count += n_gap
        offsets.append(count / fs)
        for k, parts in cols.items():
            parts.append(getattr(r, k))
        count += r.t.size
    joined = {k: np.concatenate(v) for k, v in cols.items()}
    first = rides[0]
    return MeasuredRide(
        t=np.arange(count) / fs,
        sample_rate=fs,
        car=first.car,
        rail=first.rail,
        motion=tuple(r.motion for r in rides),
        point=first.point,
        noise_rms=first.noise_rms,
        notes=[f'{len(rides)} rides joined, {gap:g} s apart'] + first.notes,
        parts=list(rides),
        offsets=offsets,
        **joined,
    )
