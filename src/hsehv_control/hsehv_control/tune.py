"""Tuning a controller: NSGA-II (pymoo) over its options (optionally the shoes' k and c too) for
ride quality against actuator effort.

Objectives (both minimised): the ride's Wd A95 (``objective='a95'``) or max pk-pk (``'max_pkpk'``)
[m/s^2], and the actuators' peak (``effort='peak'``) or rms (``'rms'``) force [N], from
:func:`hsehv_control.evaluate.evaluate` on one short ride. Constraints (``<= 0``): the peak force
below 99 % of the force limit (a design that reaches the limit saturates), and a stable design
(a design the controller refuses, e.g. an unstable closed loop, gets G = 1 and the worst
objectives). Variables are searched on a log10 scale (weights and gains span decades). The
problem follows hsehv_opt's idiom (:class:`hsehv_opt.problem.DesignProblem`): one ``_evaluate``
per population; the front is the feasible non-dominated set, the chosen design the min-max
weighted choice (both :mod:`hsehv_core.pareto`, lambda on the ride objective).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from pymoo.core.problem import Problem

from hsehv_core.pareto import nondominated_2d, select

from .errors import ControllerError, TuneCancelled
from .evaluate import DEFAULT_SETTLE_S, evaluate, ride_figures

DEFAULT_VARIABLES = {
    'skyhook': {'gain': (1.0e3, 3.0e4)},
    'lqr': {'gap_weight': (1.0e-4, 1.0), 'force_weight': (1.0e-5, 1.0e-1)},
    'lqr_map': {'gap_weight': (1.0e-4, 1.0), 'force_weight': (1.0e-5, 1.0e-1)},
    'map': {'map_gain': (0.3, 1.2), 'preview_s': (1.0e-3, 3.0e-2)},
}
"""Options searched by default, with their (low, high) bounds."""
SHOE_VARIABLES = {'k': (5.0e4, 5.0e5), 'c': (500.0, 5000.0)}
"""Bounds of the shoes' stiffness [N/m] and damping [N s/m] when ``tune_shoes``."""
SATURATION_MARGIN = 0.99
"""A design is feasible if its peak force stays below this fraction of the force limit."""


@dataclass
class TuneResult:
    """The front of a tuning run."""

    controller: str
    variables: list[str]
    """Names of the searched variables (options, then k and c if tuned)."""
    X: np.ndarray
    """Variables of the front members, (n, nv), natural units."""
    F: np.ndarray
    """[ride objective [m/s^2], effort [N]] of the front members, (n, 2), sorted by the first."""
    chosen: int
    """Index of the chosen member."""
    evaluations: int
    objective: str
    effort: str
    passive: float
    """The ride objective of the passive car as given [m/s^2]."""
    notes: list[str] = field(default_factory=list)

    @property
    def chosen_design(self) -> dict[str, float]:
        """The chosen member's variables by name."""
        return dict(zip(self.variables, (float(v) for v in self.X[self.chosen])))

    def as_dict(self) -> dict:
        return {
            'controller': self.controller,
            'variables': self.variables,
            'objective': self.objective,
            'effort': self.effort,
            'passive_m_s2': self.passive,
            'front': [
                dict(
                    zip(self.variables, map(float, x)),
                    **{f'{self.objective}_m_s2': float(f[0]), f'{self.effort}_force_n': float(f[1])},
                )
                for x, f in zip(self.X, self.F)
            ],
            'chosen': self.chosen_design,
            'chosen_index': self.chosen,
            'evaluations': self.evaluations,
            'notes': self.notes,
        }


class ControllerProblem(Problem):
    """min (ride objective, effort) over log10 of the variables, s.t. no saturation, a stable design."""

    def __init__(
        self,
        *,
        controller: str,
        bounds: Mapping[str, tuple[float, float]],
        ride: dict,
        options: Mapping[str, float] | None,
        objective: str,
        effort: str,
        shoes: tuple[str, ...],
        cancel: Callable[[], bool] | None = None,
    ) -> None:
        self.controller = controller
        self.cancel = cancel
        self.names = list(bounds)
        self.shoes = shoes
        self.ride = ride
        self.base_options = dict(options or {})
        self.objective = objective
        self.effort = effort
        self.evaluations = 0
        self.passive_cache: dict = {}
        self.map_cache: dict = {}
        lo = np.log10([bounds[n][0] for n in self.names])
        hi = np.log10([bounds[n][1] for n in self.names])
        super().__init__(n_var=len(self.names), n_obj=2, n_ieq_constr=2, xl=lo, xu=hi, vtype=float)

    def natural(self, x: np.ndarray) -> dict[str, float]:
        return {n: float(10.0**v) for n, v in zip(self.names, np.atleast_1d(x))}

    def one(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Objectives and constraints of one member (log10 variables)."""
        values = self.natural(x)
        opts = dict(self.base_options)
        kw = dict(self.ride)
        shoe = {n: values.pop(n) for n in self.shoes}
        opts.update(values)
        if shoe:
            # the design gets the tuned shoes; the plant keeps its difference from the car it was given
            car, plant = self.ride['car'], self.ride.get('plant') or self.ride['car']
            kw['car'] = replace(car, **shoe)
            kw['plant'] = replace(
                plant, **{n: v * getattr(plant, n) / getattr(car, n) for n, v in shoe.items()}
            )
        key = tuple(sorted(shoe.items()))
        if self.cancel is not None and self.cancel():
            msg = f'{self.controller}: tuning cancelled after {self.evaluations} rides'
            raise TuneCancelled(msg)
        self.evaluations += 1
        try:
            ev = evaluate(
                controller=self.controller,
                options=opts,
                passive=self.passive_cache.get(key),
                rail_map=self.map_cache.get(key),
                **kw,
            )
        except ControllerError:
            return np.array([1.0e3, 1.0e6]), np.array([1.0, 1.0])
        self.passive_cache[key] = ev.passive_ride
        if ev.rail_map is not None:
            self.map_cache[key] = ev.rail_map
        ride = ev.active.a95 if self.objective == 'a95' else ev.active.max_pkpk
        force = float(np.max(ev.active.force_peak if self.effort == 'peak' else ev.active.force_rms))
        peak = float(np.max(ev.active.force_peak))
        g_sat = peak / (SATURATION_MARGIN * kw['force_limit']) - 1.0
        if not math.isfinite(ride):
            return np.array([1.0e3, 1.0e6]), np.array([1.0, 1.0])
        return np.array([ride, force]), np.array([g_sat, -1.0])

    def _evaluate(self, x, out, *args, **kwargs):
        rows = [self.one(xi) for xi in np.atleast_2d(x)]
        out['F'] = np.array([r[0] for r in rows])
        out['G'] = np.array([r[1] for r in rows])


def tune_controller(
    *,
    controller: str,
    ride: dict,
    variables: Mapping[str, tuple[float, float]] | None = None,
    options: Mapping[str, float] | None = None,
    tune_shoes: bool = False,
    objective: str = 'a95',
    effort: str = 'peak',
    pop_size: int = 8,
    generations: int = 4,
    seed: int = 0,
    weight: float = 0.6,
    progress: Callable[[int, int], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    shoe_bounds: Mapping[str, tuple[float, float]] | None = None,
) -> TuneResult:
    """Tune ``controller`` on the ride ``ride`` (the keyword arguments of
    :func:`hsehv_control.evaluate.evaluate` but the controller's: car, plant, rail, speed, travel,
    force_limit, ...). ``variables``: option -> (low, high), default :data:`DEFAULT_VARIABLES`;
    ``tune_shoes`` adds the shoes' k and c (the plant's differ from them as the plant's from the
    car's). ``weight``: hsehv_core.pareto.select's lambda on the ride objective for the chosen design.
    ``progress(generation, evaluations)`` is called after every generation; ``cancel()`` is asked
    before every ride (true: TuneCancelled). ``shoe_bounds``: the k and c bounds of ``tune_shoes``
    (default :data:`SHOE_VARIABLES`)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize

    if objective not in ('a95', 'max_pkpk'):
        msg = f"objective must be 'a95' or 'max_pkpk', got {objective!r}"
        raise ControllerError(msg)
    if effort not in ('peak', 'rms'):
        msg = f"effort must be 'peak' or 'rms', got {effort!r}"
        raise ControllerError(msg)
    if int(pop_size) < 2 or int(generations) < 1:
        msg = f'pop_size must be >= 2 and generations >= 1, got {pop_size!r}, {generations!r}'
        raise ControllerError(msg)
    bounds = dict(variables if variables is not None else DEFAULT_VARIABLES.get(controller, {}))
    if tune_shoes:
        bounds.update(shoe_bounds if shoe_bounds is not None else SHOE_VARIABLES)
    if not bounds:
        msg = f'{controller}: nothing to tune (no variables; the passive car has no options)'
        raise ControllerError(msg)
    for name, (lo, hi) in bounds.items():
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            msg = f'bounds of {name} must be finite with 0 < low < high, got ({lo!r}, {hi!r})'
            raise ControllerError(msg)
    if not ride.get('force_limit', 1.0) > 0.0:
        msg = f'force_limit must be > 0, got {ride.get("force_limit")!r}'
        raise ControllerError(msg)
    shoes = tuple(n for n in ('k', 'c') if tune_shoes)
    problem = ControllerProblem(
        controller=controller,
        bounds=bounds,
        ride=dict(ride),
        options=options,
        objective=objective,
        effort=effort,
        shoes=shoes,
        cancel=cancel,
    )

    def callback(algorithm) -> None:
        if progress is not None:
            progress(int(algorithm.n_gen), problem.evaluations)

    res = minimize(
        problem,
        NSGA2(pop_size=int(pop_size)),
        ('n_gen', int(generations)),
        seed=int(seed),
        verbose=False,
        callback=callback,
    )
    pop = res.pop
    G = pop.get('G')
    F = pop.get('F')
    X = pop.get('X')
    feasible = np.all(G <= 0.0, axis=1)
    notes = []
    if not feasible.any():
        msg = f'{controller}: no feasible design found (every one saturates or is unstable)'
        raise ControllerError(msg)
    F, X = F[feasible], X[feasible]
    front = nondominated_2d(F)
    F, X = F[front], X[front]
    chosen = select(F, weight).index if len(F) > 1 else 0
    # the passive figure of the car as given (with tuned shoes every member has its own passive)
    passive_ride = problem.passive_cache.get(())
    if passive_ride is None:
        passive_ride = evaluate(controller='none', **ride).passive_ride
    pf = ride_figures(passive_ride, settle_s=ride.get('settle_s', DEFAULT_SETTLE_S))
    passive = pf.a95 if objective == 'a95' else pf.max_pkpk
    if tune_shoes:
        notes.append('passive: the car as given; each member rides its own shoes, passive and active')
    Xn = 10.0**X
    return TuneResult(
        controller=controller,
        variables=list(bounds),
        X=Xn,
        F=F,
        chosen=int(chosen),
        evaluations=problem.evaluations,
        objective=objective,
        effort=effort,
        passive=passive,
        notes=notes,
    )
