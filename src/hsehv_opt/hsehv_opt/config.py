"""Workflow configuration: one dataclass, loadable from YAML (plain mapping or ROS params file)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from hsehv_core.share import package_file
from hsehv_opt.algorithms import GASettings
from hsehv_opt.errors import InvalidInputError
from hsehv_opt.objectives import OBJECTIVES, SimulationSettings
from hsehv_opt.selection import validate_weight
from hsehv_opt.space import DEFAULT_LOWER, DEFAULT_UPPER, DesignSpace, FixedParameters
from hsehv_opt.surrogate import SURROGATE_KINDS
from hsehv_sim.car import KLK2, KLK2_RATED_LOAD, KLK2_RATED_SPEED


@dataclass
class OptimiserConfig:
    """Every setting of a run (SI units). Field names match config/optimiser.yaml and Optimise.srv."""

    lower: tuple[float, float, float] = DEFAULT_LOWER
    upper: tuple[float, float, float] = DEFAULT_UPPER
    mass: float = KLK2.m
    inertia: float = KLK2.J
    rated_load: float = KLK2_RATED_LOAD
    lower_shoe_distance: float = KLK2.l2
    speed: float = KLK2_RATED_SPEED
    amplitude: float = 1.0e-3
    amplitude_right: float = 0.0
    wavelength: float = 5.0
    min_frequency: float = 2.0
    objective: str = 'paper_pp'
    coupled_frequencies: bool = False
    use_d3: bool = False
    duration: float = 10.0
    dt: float = 1.0e-3
    start: str = 'rest'
    point: float = 0.0
    trip_dt: float = 2.0e-3
    trip_travel: float = 200.0
    train_samples: int = 30
    test_samples: int = 10
    surrogate: str = 'auto'
    r2_threshold: float = 0.99
    max_refine: int = 3
    refine_samples: int = 10
    rbf_sigma: float = 0.0  #: 0 means leave-one-out choice
    algorithm: str = 'nsga2'
    engine: str = 'auto'
    population: int = 100
    generations: int = 500
    crossover: float = 0.8
    mutation: float = 0.2
    seed: int = 1
    weight: float = 0.6
    verify_loads: tuple[float, ...] = (0.0, 400.0, 800.0, 1200.0, 1600.0)
    reference_grid: tuple[int, int, int] = (401, 46, 16)
    hv_every: int = 1  #: hypervolume recorded every this many generations

    # -- derived objects ------------------------------------------------------------------------
    def space(self) -> DesignSpace:
        """The design space and fixed parameters of this run."""
        fixed = FixedParameters(
            m=self.mass,
            J=self.inertia,
            rated_load=self.rated_load,
            l2=self.lower_shoe_distance,
            speed=self.speed,
            wavelength=self.wavelength,
            amplitude=self.amplitude,
            amplitude_right=self.amplitude_right,
        )
        return DesignSpace(lower=tuple(self.lower), upper=tuple(self.upper), fixed=fixed)

    def simulation(self) -> SimulationSettings:
        """The modelling choices of the true model."""
        return SimulationSettings(
            duration=self.duration,
            dt=self.dt,
            start=self.start,
            point=self.point,
            trip_dt=self.trip_dt,
            trip_travel=self.trip_travel,
        )

    def ga(self) -> GASettings:
        """The GA settings."""
        return GASettings(
            algorithm=self.algorithm,
            population=self.population,
            generations=self.generations,
            crossover=self.crossover,
            mutation=self.mutation,
            seed=self.seed,
            engine=self.engine,
        )

    def sigma(self) -> float | str:
        """The RBF width: a number, or 'loocv' for the leave-one-out choice."""
        return 'loocv' if self.rbf_sigma == 0 else float(self.rbf_sigma)

    def __post_init__(self) -> None:
        """Raise :class:`InvalidInputError` (or a subclass) with the first problem found."""
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, (tuple, list)) else [v]
            for item in vals:
                if isinstance(item, float) and not math.isfinite(item):
                    raise InvalidInputError(f'{f.name} must be finite, got {v!r}')
        self.space()
        self.simulation()
        self.ga()
        if self.objective not in OBJECTIVES:
            raise InvalidInputError(
                f'unknown objective {self.objective!r}; choose one of {", ".join(OBJECTIVES)}'
            )
        if self.surrogate not in SURROGATE_KINDS:
            raise InvalidInputError(
                f'unknown surrogate {self.surrogate!r}; choose one of {", ".join(SURROGATE_KINDS)}'
            )
        if self.train_samples < 10:
            raise InvalidInputError(
                f'train_samples must be >= 10 (10 quadratic terms), got {self.train_samples}'
            )
        if self.test_samples < 0 or self.test_samples == 1:
            raise InvalidInputError(f'test_samples must be 0 or >= 2, got {self.test_samples}')
        if not 0.0 < self.r2_threshold <= 1.0:
            raise InvalidInputError(f'r2_threshold must be in (0, 1], got {self.r2_threshold}')
        if self.max_refine < 0 or self.refine_samples < 1:
            raise InvalidInputError('max_refine must be >= 0 and refine_samples >= 1')
        if self.rbf_sigma < 0:
            raise InvalidInputError(f'rbf_sigma must be >= 0 (0: automatic), got {self.rbf_sigma}')
        if not math.isfinite(self.min_frequency) or self.min_frequency < 0:
            raise InvalidInputError(f'min_frequency must be >= 0, got {self.min_frequency}')
        validate_weight(self.weight)
        if any(load < 0 for load in self.verify_loads):
            raise InvalidInputError('verify_loads must be >= 0')
        if len(self.reference_grid) != 3 or min(self.reference_grid) < 2:
            raise InvalidInputError('reference_grid needs three sizes >= 2')
        if self.hv_every < 1:
            raise InvalidInputError('hv_every must be >= 1')

    def validate(self) -> OptimiserConfig:
        """Return self: construction has validated already (kept for callers written before that)."""
        return self

    def replace(self, **changes: Any) -> OptimiserConfig:
        """A copy with ``changes`` (converted and validated as :func:`from_mapping` does)."""
        return from_mapping(changes, base=self)


_TUPLE_FIELDS = {'lower', 'upper', 'verify_loads', 'reference_grid'}
#: Keys of config/optimiser.yaml that only the ROS node reads (ignored by the library).
NODE_ONLY_KEYS = frozenset({'max_pareto', 'pareto_dirs', 'pareto_overwrite'})
REQUEST_FIELDS = (
    'lower',
    'upper',
    'mass',
    'inertia',
    'rated_load',
    'lower_shoe_distance',
    'speed',
    'amplitude',
    'wavelength',
    'min_frequency',
    'objective',
    'coupled_frequencies',
    'use_d3',
    'train_samples',
    'test_samples',
    'surrogate',
    'r2_threshold',
    'algorithm',
    'population',
    'generations',
    'crossover',
    'mutation',
    'seed',
    'weight',
)
"""The OptimiserConfig fields an Optimise request (service and action, the same fields in this order)
may set; tests/hsehv_opt/test_request_fields.py checks the .srv, the .action and the node against it."""
REQUEST_NODE_FIELDS = (
    'max_pareto',
    'pareto_csv',
    'ride_path',
    'ride_topic',
    'controller',
    'force_objective',
    'tune_shoes',
    'force_limit',
    'tune_travel',
)
"""The request fields that the node reads itself (after REQUEST_FIELDS in the .srv and the .action);
``controller`` and the four after it select the tuning of an active-guide controller
(:func:`hsehv_control.tune.tune_controller`) instead of the passive optimisation."""


def from_mapping(data: Mapping[str, Any], base: OptimiserConfig | None = None) -> OptimiserConfig:
    """Config from a mapping (unknown keys rejected), starting from ``base`` or the defaults."""
    base = base or OptimiserConfig()
    names = {f.name: f for f in fields(OptimiserConfig)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        if key not in names:
            raise InvalidInputError(f'unknown configuration key {key!r}')
        default = getattr(base, key)
        try:
            if key in _TUPLE_FIELDS:
                cast = int if key == 'reference_grid' else float
                value = tuple(cast(v) for v in value)
            elif isinstance(default, bool):
                if not isinstance(value, bool):
                    raise TypeError('expected true or false')
            elif isinstance(default, int):
                if isinstance(value, bool) or float(value) != int(value):
                    raise TypeError('expected an integer')
                value = int(value)
            elif isinstance(default, float):
                value = float(value)
            elif isinstance(default, str):
                if not isinstance(value, str):
                    raise TypeError('expected a string')
        except (TypeError, ValueError, OverflowError) as exc:
            raise InvalidInputError(f'configuration key {key!r}: bad value {value!r} ({exc})') from exc
        changes[key] = value
    return dataclasses.replace(base, **changes)


def default_config_path() -> Path:
    """config/optimiser.yaml of this copy of hsehv_opt (installed share, or the source tree when run
    from source: :func:`hsehv_core.share.package_file`, the lookup the node uses too)."""
    return package_file('hsehv_opt', 'config/optimiser.yaml')


def load_config(path: str | Path | None = None, base: OptimiserConfig | None = None) -> OptimiserConfig:
    """Read a YAML file (plain mapping, or a ROS params file ``<node>: ros__parameters: {...}``)."""
    p = Path(path) if path is not None else default_config_path()
    if path is None and not p.exists():
        return base or OptimiserConfig()
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise InvalidInputError(f'cannot read config {p}: {exc.strerror or exc}') from exc
    except yaml.YAMLError as exc:
        raise InvalidInputError(f'config {p} is not valid YAML: {exc}') from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InvalidInputError(f'config {p} must hold a mapping')
    if len(data) == 1:
        (only,) = data.values()
        if isinstance(only, dict) and 'ros__parameters' in only:
            data = only['ros__parameters'] or {}
    data = {k: v for k, v in data.items() if k not in NODE_ONLY_KEYS}
    return from_mapping(data, base)
