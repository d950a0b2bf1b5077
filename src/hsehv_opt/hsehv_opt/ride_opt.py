"""Optimise the car that was measured: identify it from a ride, then optimise k, c, L for it under
the identified rail.

The true model of d1 (:class:`RideModel`) is the ISO 18738 objective of a whole jerk-limited trip
at the measured speed (acceleration and jerk as measured) over random rails drawn from the
identified PSD, the smooth part and the joint steps (:meth:`Identification.rail_profile`), one
realisation per seed; d1 of a design is the mean over the seeds of the max peak-to-peak (or A95)
of its Wd-weighted side-to-side acceleration (hsehv_analysis), simulated for all designs at once
(:func:`hsehv_sim.batch_trip.simulate_trip_batch`). The workflow of :mod:`hsehv_opt.workflow`
(LHS, surrogate, NSGA-II, min-max selection) then runs on that model, with the measured car's m, J,
l2 and speed, coupled natural frequencies, and bounds around the measured design unless given;
the chosen design and the measured one are verified over the same rails. :func:`tradeoff` says
whether the result is a genuine trade-off (front width, where the chosen design lies in the bounds).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hsehv_analysis.iso.analysis import analyse
from hsehv_analysis.recordings.recording import Recording
from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import InvalidInputError
from hsehv_opt.identify import (
    Identification,
    IdentificationError,
    IdentifyOptions,
    identify,
)
from hsehv_opt.space import DesignSpace, check_designs
from hsehv_opt.workflow import ProgressHook, WorkflowResult, run
from hsehv_sim.batch_trip import simulate_trip_batch
from hsehv_sim.motion import JerkLimitedTrip

#: Bounds around the measured design, as factors of its k and c and offsets of its L [m].
K_FACTORS = (0.5, 4.0)
C_FACTORS = (0.5, 20.0)
L_OFFSETS = (-0.3, 0.3)
RIDE_SEEDS = (0, 1, 2)
RIDE_DT = 1.0 / 256.0
"""Step of the ride model's trips [s] (256 Hz, the lowest rate the ISO analysis takes)."""


class RideModel:
    """d1 of designs for the measured car over rails with the identified PSD (duck-types TrueModel).

    Its d1 falls steeply at small damping and is smooth in ln c and ln k, so the surrogate takes k
    and c through their logarithms (:attr:`surrogate_log`)."""

    surrogate_log = (True, True, False)
    chunk_designs = 10
    """Designs simulated together between two cancel checks (hsehv_opt.evaluation.chunk_size)."""

    def __init__(
        self,
        ident: Identification,
        space: DesignSpace,
        *,
        objective: str = 'iso_max_pp',
        seeds: Sequence[int] = RIDE_SEEDS,
        travel: float = 200.0,
        dt: float = RIDE_DT,
        point: float = 0.0,
    ) -> None:
        if objective not in ('iso_max_pp', 'iso_a95'):
            raise InvalidInputError(
                f'a ride is optimised on an ISO objective (iso_max_pp, iso_a95), got {objective!r}'
            )
        if not seeds:
            raise InvalidInputError('at least one rail seed is needed')
        if not math.isfinite(travel) or travel <= 0.0:
            raise InvalidInputError(f'trip travel must be > 0, got {travel!r}')
        self.ident = ident
        self.space = space
        self.objective = objective
        self.seeds = tuple(int(s) for s in seeds)
        self.point = float(point)
        self.dt = float(dt)
        run_ = max(ident.runs, key=lambda r: r.duration)
        self.motion = JerkLimitedTrip(
            travel=float(travel),
            speed=abs(run_.speed),
            acceleration=max(run_.motion.get('a_max', 1.0), 0.1),
            jerk=max(run_.motion.get('jerk_max', 1.0), 0.1),
            start_height=20.0,
        )
        self.rails = [ident.rail_profile(seed=s, start=0.0, length=float(travel) + 60.0) for s in self.seeds]
        self.evaluations = 0

    @property
    def note(self) -> str:
        i = self.ident
        m = self.motion
        return (
            f'{self.objective} of the Wd-weighted side-to-side acceleration, constant-speed region of a '
            f'{m.travel:g} m trip at {m.speed:.2f} m/s ({m.acceleration:.2f} m/s^2, {m.jerk:.2f} m/s^3), '
            f'mean over {len(self.seeds)} random rails (seeds {list(self.seeds)}) with the PSD identified '
            f'from {i.source or "the ride"} (rms {1e3 * i.rail_rms():.3f} mm, joint steps rms '
            f'{1e3 * i.joint_rms:.3f} mm every {i.joint_spacing:g} m), dt {self.dt:g} s'
        )

    def per_rail(self, x: np.ndarray, load: float | np.ndarray = 0.0) -> np.ndarray:
        """d1 [m/s^2] of designs (n, 3) on every rail, (n, seeds)."""
        x = check_designs(x)
        f = self.space.fixed
        l1 = x[:, 2] - f.l2
        if np.any(l1 <= 0.0):
            raise InvalidInputError('every design needs L > l2 (l1 = L - l2 > 0)')
        loads = np.broadcast_to(np.asarray(load, float), (len(x),))
        out = np.empty((len(x), len(self.rails)))
        for value in np.unique(loads):
            rows = np.flatnonzero(loads == value)
            for j, rail in enumerate(self.rails):
                t, acc, vert = simulate_trip_batch(
                    x[rows, 0],
                    x[rows, 1],
                    l1[rows],
                    l2=f.l2,
                    m=f.m,
                    J=f.J,
                    load=float(value),
                    rail=rail,
                    motion=self.motion,
                    dt=self.dt,
                    point=self.point,
                )
                for i, row in enumerate(rows):
                    rec = Recording(
                        times=t,
                        x=np.zeros_like(t),
                        y=acc[i],
                        z=vert,
                        sample_rate=1.0 / self.dt,
                        source='ride model',
                    )
                    pp = analyse(rec)[0].vibration['y'].pp
                    out[row, j] = pp.max_pkpk if self.objective == 'iso_max_pp' else pp.a95
        self.evaluations += len(x)
        return out

    def d1(self, x: np.ndarray, load: float | np.ndarray = 0.0) -> np.ndarray:
        """Mean over the rails of d1 [m/s^2] of designs (n, 3) at passenger ``load`` [kg]."""
        return self.per_rail(x, load).mean(axis=1)


@dataclass
class RideOptimisation:
    """Identification, optimisation and verification of the measured car."""

    identification: Identification
    result: WorkflowResult
    measured_x: np.ndarray
    """The measured design (k, c, L) [N/m, N s/m, m]."""
    measured_d1: np.ndarray
    """d1 of the measured design on each rail [m/s^2]."""
    chosen_d1: np.ndarray
    """d1 of the chosen design on each rail [m/s^2]."""
    tradeoff: dict
    warnings: list[str] = field(default_factory=list)
    wall_s: float = 0.0

    def as_dict(self, front_limit: int | None = None) -> dict:
        out = self.result.to_dict(front_limit=front_limit)
        k, c, L = (float(v) for v in self.measured_x)
        out['from_ride'] = {
            'identification': self.identification.as_dict(),
            'measured_design': {'k_n_m': k, 'c_n_s_m': c, 'L_m': L},
            'measured_d1_per_rail': self.measured_d1.tolist(),
            'measured_d1': float(np.mean(self.measured_d1)),
            'chosen_d1_per_rail': self.chosen_d1.tolist(),
            'chosen_d1': float(np.mean(self.chosen_d1)),
            'improvement': 1.0 - float(np.mean(self.chosen_d1) / np.mean(self.measured_d1)),
            'bounds': {'lower': list(self.result.config.lower), 'upper': list(self.result.config.upper)},
            'tradeoff': self.tradeoff,
            'warnings': list(self.warnings),
            'wall_s': self.wall_s,
        }
        return out


def ride_travel(ident: Identification) -> float:
    """Travel of the trips of the ride model: that of the longest measured run [m] (at least 100 m)."""
    run = max(ident.runs, key=lambda r: r.duration)
    return max(100.0, round(float(run.motion.get('travel', 0.0)), 1))


def ride_bounds(ident: Identification) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Bounds around the measured design: k x (0.5, 4), c x (0.5, 20), L -+ 0.3 m."""
    L = ident.car.l1 + ident.car.l2
    lo = (ident.k * K_FACTORS[0], ident.c * C_FACTORS[0], max(L + L_OFFSETS[0], ident.car.l2 + 0.1))
    hi = (ident.k * K_FACTORS[1], ident.c * C_FACTORS[1], L + L_OFFSETS[1])
    return lo, hi


def tradeoff(
    result: WorkflowResult,
    *,
    tol: float = 0.01,
    sensitivity: dict[str, float] | None = None,
    immaterial: float = 0.02,
) -> dict:
    """Is the result a genuine trade-off? Front width in each objective and in each variable, and
    where the chosen design lies in the bounds (0 = lower, 1 = upper). ``sensitivity``: relative
    change of the verified d1 when a variable on its bound is moved to mid-range; a variable whose
    change is below ``immaterial`` does not count against the trade-off (d1 does not depend on it)."""
    cfg = result.config
    lo, hi = np.array(cfg.lower), np.array(cfg.upper)
    pos = (np.asarray(result.chosen_x) - lo) / (hi - lo)
    names = ('k', 'c', 'L')
    on = [n for n, p in zip(names, pos) if p < tol or p > 1.0 - tol]
    sensitivity = sensitivity or {}
    material = [n for n in on if abs(sensitivity.get(n, 1.0)) >= immaterial]
    F = result.front_F
    X = result.front_X
    width = {
        'd1_m_s2': float(F[:, 0].max() - F[:, 0].min()),
        'd2_hz': float(F[:, 1].max() - F[:, 1].min()),
        'd1_relative': float((F[:, 0].max() - F[:, 0].min()) / max(F[:, 0].min(), 1e-12)),
    }
    spread = {n: float((X[:, i].max() - X[:, i].min()) / (hi[i] - lo[i])) for i, n in enumerate(names)}
    front = len(F) >= 3 and width['d1_relative'] > 0.05 and width['d2_hz'] > 0.1
    genuine = front and not material
    return {
        'chosen_position_in_bounds': dict(zip(names, (float(p) for p in pos))),
        'chosen_on_bounds': on,
        'bound_limited': material,
        'front_is_tradeoff': bool(front),
        'bound_sensitivity': {n: float(sensitivity[n]) for n in on if n in sensitivity},
        'front_width': width,
        'front_spread_in_bounds': spread,
        'front_size': len(F),
        'genuine': bool(genuine),
        'rule': f'front_is_tradeoff: >= 3 front points, d1 range > 5 % of its minimum, d2 range > 0.1 Hz; '
        f'genuine: that, and no variable on a bound (within {100 * tol:g} % of the range) that changes '
        f'd1 by >= {100 * immaterial:g} % when moved to mid-range (those are bound_limited: the '
        'optimum lies beyond the bound)',
    }


def optimise_from_ride(
    config: OptimiserConfig,
    ride: str | Path | Recording | Identification,
    *,
    m: float,
    J: float,
    l1: float,
    l2: float,
    topic: str | None = None,
    lower: Sequence[float] | None = None,
    upper: Sequence[float] | None = None,
    seeds: Sequence[int] = RIDE_SEEDS,
    identify_options: IdentifyOptions | None = None,
    progress: ProgressHook | None = None,
    cancel: Callable[[], bool] | None = None,
    evaluator=None,
) -> RideOptimisation:
    """Identify the car in ``ride`` (or take an identification), optimise it, verify over the same rails.
    ``evaluator``: where the true model runs (hsehv_opt.evaluation; default: in this thread).

    Refuses (IdentificationError) when the identification is not trusted: an optimum for a car that
    was not identified would be a wrong number."""
    t0 = time.perf_counter()
    if isinstance(ride, Identification):
        ident = ride
    else:
        if progress is not None:
            progress('identifying', None)
        ident = identify(ride, m=m, J=J, l1=l1, l2=l2, topic=topic, options=identify_options)
    if not ident.trusted:
        raise IdentificationError(
            'the car could not be identified from the ride: ' + '; '.join(ident.warnings)
        )
    b_lo, b_hi = ride_bounds(ident)
    lo = tuple(float(v) for v in lower) if lower is not None and any(lower) else b_lo
    hi = tuple(float(v) for v in upper) if upper is not None and any(upper) else b_hi
    objective = config.objective if config.objective in ('iso_max_pp', 'iso_a95') else 'iso_max_pp'
    cfg = config.replace(
        mass=float(m),
        inertia=float(J),
        lower_shoe_distance=float(l2),
        speed=ident.speed,
        lower=lo,
        upper=hi,
        objective=objective,
        coupled_frequencies=True,
    ).validate()
    point = identify_options.point if identify_options is not None else 0.0
    model = RideModel(
        ident, cfg.space(), objective=objective, seeds=seeds, travel=ride_travel(ident), point=point
    )
    result = run(cfg, progress=progress, cancel=cancel, model=model, evaluator=evaluator)
    measured = np.array([ident.k, ident.c, l1 + l2])
    both = model.per_rail(np.vstack([measured, result.chosen_x]))
    warnings = []
    first = tradeoff(result)
    sens = {}
    names = ('k', 'c', 'L')
    for name in first['chosen_on_bounds']:
        i = names.index(name)
        x_mid = np.array(result.chosen_x, float)
        x_mid[i] = 0.5 * (cfg.lower[i] + cfg.upper[i])
        sens[name] = float(model.d1(x_mid[None, :])[0] / np.mean(both[1]) - 1.0)
    trade = tradeoff(result, sensitivity=sens)
    for name in trade['bound_limited']:
        warnings.append(
            f'{name} of the chosen design lies on its bound and matters: d1 is '
            f'{100 * trade["bound_sensitivity"][name]:+.1f} % at mid-range '
            '(the optimum lies beyond the bound)'
        )
    if not trade['front_is_tradeoff']:
        warnings.append('the front is not a trade-off: d1 and f1 hardly conflict (see tradeoff)')
    return RideOptimisation(
        identification=ident,
        result=result,
        measured_x=measured,
        measured_d1=both[0],
        chosen_d1=both[1],
        tradeoff=trade,
        warnings=warnings,
        wall_s=time.perf_counter() - t0,
    )
