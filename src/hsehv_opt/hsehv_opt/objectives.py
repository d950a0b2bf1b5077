"""Objectives and constraints of the optimisation (eq 20-23) and the true model of d1.

* d1: peak-to-peak horizontal acceleration [m/s^2] by the hsehv_sim simulator, with a selectable
  definition (:data:`OBJECTIVES`).
* d2 = -f1 and d3 = -f2 [Hz] (eq 20 with the sign the notes restore), decoupled eq 17 as the paper
  or the coupled undamped eigenfrequencies.
* Constraints (eq 21) at full load: f1, f2 > threshold [Hz], as pymoo inequalities ``G <= 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hsehv_opt.errors import InvalidInputError
from hsehv_opt.iso import iso_objective
from hsehv_opt.space import DesignSpace, check_designs
from hsehv_sim.frequencies import coupled_frequencies, decoupled_frequencies
from hsehv_sim.sine import peak_to_peak_sine
from hsehv_sim.steady import steady_peak_to_peak

#: d1 definitions.
OBJECTIVES = ('paper_pp', 'steady_pp', 'iso_max_pp', 'iso_a95')
OBJECTIVE_NOTES = {
    'paper_pp': 'unweighted max-min of the horizontal acceleration at the mass centre, eq 13 sine '
    'excitation of rail 1 only, from rest, over [0, duration], sampled every dt, by '
    'precise integration (hsehv_sim.sine.peak_to_peak_sine), empty car',
    'steady_pp': 'closed-form peak-to-peak of the periodic steady state (hsehv_sim.steady), empty car',
    'iso_max_pp': 'ISO 18738 maximum peak-to-peak of the Wd-weighted floor acceleration in the '
    'constant-speed region of a whole trip (hsehv_sim.trip + hsehv_analysis)',
    'iso_a95': 'ISO 18738 A95 of the Wd-weighted floor acceleration in the constant-speed region of '
    'a whole trip (hsehv_sim.trip + hsehv_analysis)',
}


def natural_frequencies(
    x: np.ndarray, space: DesignSpace, *, load: float = 0.0, coupled: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """(f1, f2) [Hz] of designs (n, 3) at ``load`` [kg]: eq 17 or coupled eigenfrequencies."""
    x = np.atleast_2d(np.asarray(x, float))
    fixed = space.fixed
    k, L = x[:, 0], x[:, 2]
    l1, l2 = L - fixed.l2, fixed.l2
    frequencies = coupled_frequencies if coupled else decoupled_frequencies
    return frequencies(k, l1, l2, m=fixed.m, J=fixed.J, load=load)


def frequency_constraints(
    x: np.ndarray, space: DesignSpace, *, threshold: float = 2.0, coupled: bool = False
) -> np.ndarray:
    """Eq 21 at full load as pymoo inequalities, (n, 2): threshold - f_i <= 0 is feasible."""
    f1, f2 = natural_frequencies(x, space, load=space.fixed.rated_load, coupled=coupled)
    return np.column_stack([threshold - f1, threshold - f2])


@dataclass(frozen=True)
class SimulationSettings:
    """Modelling choices of the paper_pp objective (the paper leaves them out; stated here)."""

    duration: float = 10.0  #: window [s]
    dt: float = 1.0e-3  #: step and sampling interval [s]
    start: str = 'rest'  #: "rest" or "steady"
    point: float = 0.0  #: height above the mass centre where acceleration is taken [m]
    trip_dt: float = 2.0e-3  #: step of the whole-trip simulation (ISO objectives) [s]
    trip_travel: float = 200.0  #: travel of the simulated trip (ISO objectives) [m]

    def __post_init__(self) -> None:
        """Raise :class:`InvalidInputError` with the first unusable setting."""
        for name in ('duration', 'dt', 'trip_dt', 'trip_travel'):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v <= 0.0:
                raise InvalidInputError(f'simulation {name} must be finite and > 0, got {v!r}')
        if self.dt > self.duration:
            raise InvalidInputError('simulation dt must not exceed the duration')
        if self.start not in ('rest', 'steady'):
            raise InvalidInputError(f"simulation start must be 'rest' or 'steady', got {self.start!r}")
        if not math.isfinite(float(self.point)):
            raise InvalidInputError('simulation point must be finite')


class TrueModel:
    """d1 of designs by the simulator (one batch call per array), with an evaluation counter."""

    def __init__(
        self, space: DesignSpace, objective: str = 'paper_pp', settings: SimulationSettings | None = None
    ) -> None:
        if objective not in OBJECTIVES:
            raise InvalidInputError(f'unknown objective {objective!r}; choose one of {OBJECTIVES}')
        self.space = space
        self.objective = objective
        self.settings = settings or SimulationSettings()
        self.evaluations = 0

    @property
    def note(self) -> str:
        """Description of the d1 definition and its modelling choices."""
        s = self.settings
        f = self.space.fixed
        extra = (
            f'; A1 = {f.amplitude:g} m, A2 = {f.amplitude_right:g} m, v = {f.speed:g} m/s, '
            f'wavelength = {f.wavelength:g} m'
        )
        if self.objective.startswith('iso_'):
            extra += f', trip travel = {s.trip_travel:g} m, dt = {s.trip_dt:g} s'
        if self.objective == 'paper_pp':
            extra += (
                f', duration = {s.duration:g} s, dt = {s.dt:g} s, start = {s.start}, point = {s.point:g} m'
            )
        return OBJECTIVE_NOTES[self.objective] + extra

    def d1(self, x: np.ndarray, load: float | np.ndarray = 0.0) -> np.ndarray:
        """True d1 [m/s^2] of designs (n, 3) at passenger ``load`` [kg]."""
        x = check_designs(x)
        f = self.space.fixed
        k, c, L = x[:, 0], x[:, 1], x[:, 2]
        l1 = L - f.l2
        if np.any(l1 <= 0.0):
            raise InvalidInputError('every design needs L > l2 (l1 = L - l2 > 0)')
        self.evaluations += len(x)
        common = dict(
            m=f.m,
            J=f.J,
            load=load,
            speed=f.speed,
            amplitude=f.amplitude,
            amplitude_right=f.amplitude_right,
            wavelength=f.wavelength,
            point=self.settings.point,
        )
        if self.objective == 'paper_pp':
            return np.asarray(
                peak_to_peak_sine(
                    k,
                    c,
                    l1,
                    f.l2,
                    duration=self.settings.duration,
                    dt=self.settings.dt,
                    start=self.settings.start,
                    **common,
                ),
                float,
            )
        if self.objective == 'steady_pp':
            return np.asarray(steady_peak_to_peak(k, c, l1, f.l2, **common), float)
        loads = np.broadcast_to(np.asarray(load, float), (len(x),))
        return np.array([self._iso_one(xi, li) for xi, li in zip(x, loads)])

    def _iso_one(self, x: np.ndarray, load: float) -> float:
        return iso_objective(
            self.space,
            x,
            load=load,
            objective=self.objective,
            dt=self.settings.trip_dt,
            travel=self.settings.trip_travel,
        )


def d3_linear_fit(d2: np.ndarray, d3: np.ndarray) -> tuple[float, float, float]:
    """Eq 32: least-squares line d3 = p1 d2 + p2 and its R^2."""
    d2, d3 = np.asarray(d2, float), np.asarray(d3, float)
    p1, p2 = np.polyfit(d2, d3, 1)
    resid = d3 - (p1 * d2 + p2)
    r2 = 1.0 - float(resid @ resid) / float(np.sum((d3 - d3.mean()) ** 2))
    return float(p1), float(p2), r2
