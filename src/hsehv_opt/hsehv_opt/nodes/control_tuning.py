"""The optimiser's tuning of an active-guide controller: ``controller`` in ``~/optimise`` and the action.

With ``controller`` set (skyhook, lqr, map, lqr_map), the run is :func:`hsehv_control.tune.tune_controller`
instead of the passive workflow: NSGA-II over the controller's options (and with ``tune_shoes`` the
shoes' k and c within the request's k, c bounds), two objectives (the ride's Wd A95, or its max
pk-pk with ``objective`` iso_max_pp, against the peak or rms actuator force), the force limit and a
stable closed loop as constraints. The car is the node's (``mass``, ``inertia``,
``lower_shoe_distance``) with the KLK2's k, c and l1 (the optimiser has no nominal shoes: it searches
them); the ride is ``tune_travel`` metres at the node's ``speed`` over its sine rail (``amplitude``,
``wavelength``), with the default actuator and sensors. ``seed`` and ``weight`` are the request's
(or the node's) as for the passive run; ``population`` and ``generations`` the request's, 0 giving
8 and 4 (the node's defaults are sized for the surrogate's search).

The response carries the front as Design rows (k, c, L of each member's car, d1 = its ride objective
by simulation, d2 = d3 = NaN), the effort of each in ``pareto_force`` [N] and the tuned options in
``controller_options`` (JSON with units). A request the tuning cannot serve (an unknown controller,
a field that does not apply, no stable design within the limit, a non-finite figure) is refused with
the reason.
"""

from __future__ import annotations

import json
import math
import types
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from hsehv_msgs.msg import Design

from hsehv_control.errors import ControllerError, TuneCancelled
from hsehv_control.evaluate import DEFAULT_SETTLE_S
from hsehv_control.tune import DEFAULT_VARIABLES, SATURATION_MARGIN, TuneResult, tune_controller
from hsehv_core.pareto import select
from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import CancelledError, InvalidInputError
from hsehv_sim.active.actuator import DEFAULT_FORCE_LIMIT
from hsehv_sim.car import KLK2
from hsehv_sim.rail import SineProfile

CONTROLLERS = tuple(DEFAULT_VARIABLES)
"""Controllers the request may name (those with options to tune)."""
DEFAULT_TUNE_TRAVEL = 40.0
"""Travel of the tuning ride when the request gives none [m] (the command line's default)."""
TRAVEL_RANGE = (10.0, 2000.0)
"""Travel of the tuning ride [m]."""
FORCE_LIMIT_RANGE = (1.0, 5.0e4)
"""Actuator force limit of a request [N]."""
DEFAULT_POPULATION = 8
DEFAULT_GENERATIONS = 4
"""Population and generations of a tuning whose request gives none (the command line's defaults; the
node's own, made for the surrogate, would ride the car tens of thousands of times)."""
RIDE_OBJECTIVES = {'': 'a95', 'iso_a95': 'a95', 'iso_max_pp': 'max_pkpk'}
"""The request's ``objective`` -> the tuning's ride objective (empty: Wd A95)."""
MIN_WINDOW_S = 2.01
"""Shortest figures window of a tuning ride after the settling time [s] (hsehv_control's 2 s, a
sample's margin)."""
UNITS = {
    'gain': 'N s/m',
    'highpass_hz': 'Hz',
    'gap_weight': '1',
    'force_weight': '1',
    'map_gain': '1',
    'preview_s': 's',
    'k': 'N/m',
    'c': 'N s/m',
}
"""Units of the tuned variables in ``controller_options``."""


def wanted(req) -> bool:
    """True if the request asks for a controller's tuning."""
    return bool(req.controller.strip())


def tuning_request(req, cfg: OptimiserConfig) -> dict:
    """tune_controller()'s keyword arguments for ``req`` (InvalidInputError with the reason)."""
    name = req.controller.strip()
    if name not in CONTROLLERS:
        msg = f'unknown controller {name!r}; choose one of {", ".join(CONTROLLERS)}'
        raise InvalidInputError(msg)
    if req.ride_path.strip() or req.pareto_csv.strip():
        msg = 'controller: ride_path and pareto_csv do not apply to the tuning of a controller'
        raise InvalidInputError(msg)
    objective = RIDE_OBJECTIVES.get(req.objective.strip())
    if objective is None:
        msg = f'controller: objective must be iso_a95 or iso_max_pp (or empty), got {req.objective.strip()!r}'
        raise InvalidInputError(msg)
    effort = req.force_objective.strip() or 'peak'
    if effort not in ('peak', 'rms'):
        msg = f"force_objective must be 'peak' or 'rms', got {effort!r}"
        raise InvalidInputError(msg)
    limit = float(req.force_limit) or DEFAULT_FORCE_LIMIT
    travel = float(req.tune_travel) or DEFAULT_TUNE_TRAVEL
    for field, v, (lo, hi), unit in (
        ('force_limit', limit, FORCE_LIMIT_RANGE, 'N'),
        ('tune_travel', travel, TRAVEL_RANGE, 'm'),
    ):
        if not (math.isfinite(v) and lo <= v <= hi):
            msg = f'{field} must be finite and in [{lo:g}, {hi:g}] {unit}, got {v!r}'
            raise InvalidInputError(msg)
    if travel / cfg.speed < DEFAULT_SETTLE_S + MIN_WINDOW_S:
        msg = (
            f'tune_travel {travel:g} m at {cfg.speed:g} m/s is a ride of {travel / cfg.speed:.3g} s: the '
            f'figures need {DEFAULT_SETTLE_S:g} s of settling and {MIN_WINDOW_S:g} s after it'
        )
        raise InvalidInputError(msg)
    car = replace(KLK2, m=cfg.mass, J=cfg.inertia, l2=cfg.lower_shoe_distance)
    ride = {
        'car': car,
        'plant': car,
        'rail': SineProfile(
            amplitude_left=cfg.amplitude, amplitude_right=cfg.amplitude_right, wavelength=cfg.wavelength
        ),
        'speed': cfg.speed,
        'travel': travel,
        'force_limit': limit,
    }
    return {
        'controller': name,
        'ride': ride,
        'tune_shoes': bool(req.tune_shoes),
        'shoe_bounds': {'k': (cfg.lower[0], cfg.upper[0]), 'c': (cfg.lower[1], cfg.upper[1])},
        'objective': objective,
        'effort': effort,
        'pop_size': int(req.population) or DEFAULT_POPULATION,
        'generations': int(req.generations) or DEFAULT_GENERATIONS,
        'seed': cfg.seed,
        'weight': cfg.weight,
    }


def run_tuning(kw: dict, *, cancel: Callable[[], bool], progress: Callable) -> TuneResult:
    """Run the tuning; progress as the workflow's (phase 'searching', one report per generation).
    CancelledError when cancelled; InvalidInputError when no stable design within the limit exists."""

    def report(generation: int, evaluations: int) -> None:
        # hypervolume: none for a controller front (its units are not the Optimise ones)
        progress(
            'searching',
            types.SimpleNamespace(generation=generation, evaluations=evaluations, hypervolume=math.nan),
        )

    progress('searching', types.SimpleNamespace(generation=0, evaluations=0, hypervolume=math.nan))
    try:
        return tune_controller(**kw, progress=report, cancel=cancel)
    except TuneCancelled as exc:
        raise CancelledError(str(exc)) from None
    except ControllerError as exc:
        raise InvalidInputError(str(exc)) from None


def problems(res: TuneResult, limit: float) -> list[str]:
    """Why a tuning result cannot be trusted (empty: it can)."""
    out = []
    if not (np.all(np.isfinite(res.F)) and np.all(np.isfinite(res.X))):
        out.append('a front member has a non-finite objective or variable')
    if np.any(res.F[:, 0] <= 0):
        out.append('a front member has a ride objective <= 0')
    if res.effort == 'peak' and np.any(res.F[:, 1] >= SATURATION_MARGIN * limit):
        out.append(f'a front member reaches the force limit {limit:g} N')
    return out


def fill(out, res: TuneResult, kw: dict, idx: np.ndarray, wall_s: float) -> None:
    """Fill the Optimise response (or action result) ``out`` from ``res``, its members ``idx``."""
    car = kw['ride']['car']
    n = len(res.F)
    names = res.variables

    def design(i: int) -> Design:
        values = dict(zip(names, res.X[i]))
        return Design(
            k=float(values.get('k', car.k)),
            c=float(values.get('c', car.c)),
            shoe_distance=float(car.l1 + car.l2),
            d1=float(res.F[i, 0]),
            d2=math.nan,
            d3=math.nan,
        )

    sel = select(res.F, kw['weight']) if n > 1 else None
    out.success = True
    out.chosen = design(res.chosen)
    out.chosen_d1_verified = float(res.F[res.chosen, 0])  # by simulation: there is no surrogate
    out.chosen_mu = float(sel.mu) if sel is not None else 0.0
    out.pareto = [design(int(i)) for i in idx]
    out.pareto_size = n
    out.pareto_force = [float(res.F[i, 1]) for i in idx]
    out.r2_train = out.r2_test = out.hypervolume = math.nan
    out.reference_point = []
    out.coefficient_names, out.coefficients = [], []
    out.evaluations = out.true_evaluations = int(res.evaluations)
    out.wall_time = float(wall_s)
    front = [dict(zip(names, map(float, res.X[i]))) for i in idx]
    out.controller_options = json.dumps(
        {
            'controller': res.controller,
            'variables': names,
            'units': {v: UNITS.get(v, '') for v in names},
            'objective': res.objective,
            'effort': res.effort,
            'passive_m_s2': float(res.passive),
            'chosen': res.chosen_design,
            'front': front,
        }
    )
    chosen = ', '.join(f'{k} = {v:.4g} {UNITS.get(k, "")}'.rstrip() for k, v in res.chosen_design.items())
    out.message = (
        f'done: {res.controller} tuned: {chosen}; {res.objective} {res.F[res.chosen, 0]:.4g} m/s^2 '
        f'(passive {res.passive:.4g}), {res.effort} force {res.F[res.chosen, 1]:.4g} N; '
        f'{n} front points ({len(idx)} returned) from {res.evaluations} rides, {wall_s:.2f} s'
    )
