"""Design space (k, c, L) and the fixed car/rail parameters of the optimisation.

SI units: k [N/m], c [N s/m], L [m]. The paper's Table 2 and eqs 20-34 give k in kN/m; use
:data:`PAPER_UNIT_SCALE` to convert a design to that basis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hsehv_opt.errors import InvalidDesignSpaceError
from hsehv_sim.car import KLK2, KLK2_RATED_LOAD, KLK2_RATED_SPEED

#: Names, SI units and paper units of the three design variables (eq 18).
VARIABLES: tuple[str, str, str] = ('k', 'c', 'L')
SI_UNITS: tuple[str, str, str] = ('N/m', 'N s/m', 'm')
PAPER_UNITS: tuple[str, str, str] = ('kN/m', 'N s/m', 'm')
#: Multiply an SI design by this to get the paper's basis (x1 = k in kN/m).
PAPER_UNIT_SCALE = np.array([1e-3, 1.0, 1.0])

#: Eq 23 in SI.
DEFAULT_LOWER = (2.0e5, 500.0, 6.4)
DEFAULT_UPPER = (5.0e5, 5000.0, 6.7)


def _finite_positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidDesignSpaceError(f'{name} must be a number, got {value!r}') from exc
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidDesignSpaceError(f'{name} must be finite and > 0, got {value!r}')
    return v


@dataclass(frozen=True)
class FixedParameters:
    """Car and excitation parameters that the optimiser does not change (Table 1, Sec 2.3);
    the car defaults are :data:`hsehv_sim.car.KLK2`'s."""

    m: float = KLK2.m  #: empty car mass [kg]
    J: float = KLK2.J  #: moment of inertia [kg m^2]
    rated_load: float = KLK2_RATED_LOAD  #: full load for the eq 21 constraints [kg]
    l2: float = KLK2.l2  #: mass centre to the lower shoes [m]; l1 = L - l2
    speed: float = KLK2_RATED_SPEED  #: rated speed [m/s]
    wavelength: float = 5.0  #: rail profile wavelength [m]
    amplitude: float = 1.0e-3  #: rail deviation amplitude A1 [m] (the paper does not give it)
    amplitude_right: float = 0.0  #: amplitude A2 of the other rail [m] (eq 13 uses 0)

    def __post_init__(self) -> None:
        """Raise :class:`InvalidDesignSpaceError` when a value is unusable."""
        for name in ('m', 'J', 'l2', 'speed', 'wavelength', 'amplitude'):
            _finite_positive(name, getattr(self, name))
        for name in ('rated_load', 'amplitude_right'):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0.0:
                raise InvalidDesignSpaceError(f'{name} must be finite and >= 0, got {v!r}')


@dataclass(frozen=True)
class DesignSpace:
    """Box bounds of (k [N/m], c [N s/m], L [m]) and the fixed parameters."""

    lower: tuple[float, float, float] = DEFAULT_LOWER
    upper: tuple[float, float, float] = DEFAULT_UPPER
    fixed: FixedParameters = field(default_factory=FixedParameters)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'lower', tuple(float(v) for v in np.ravel(self.lower)))
        object.__setattr__(self, 'upper', tuple(float(v) for v in np.ravel(self.upper)))
        # the bounds: three finite values each, lower < upper, k, c > 0, L > l2
        if len(self.lower) != 3 or len(self.upper) != 3:
            raise InvalidDesignSpaceError(
                f'bounds need 3 values (k, c, L), got {len(self.lower)} and {len(self.upper)}'
            )
        lo, hi = np.array(self.lower), np.array(self.upper)
        for i, name in enumerate(VARIABLES):
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i])):
                raise InvalidDesignSpaceError(f'bounds of {name} must be finite, got [{lo[i]!r}, {hi[i]!r}]')
            if lo[i] > hi[i]:
                raise InvalidDesignSpaceError(
                    f'bounds of {name} are reversed: lower {lo[i]:g} > upper {hi[i]:g} {SI_UNITS[i]}'
                )
            if lo[i] == hi[i]:
                raise InvalidDesignSpaceError(
                    f'bounds of {name} are empty: lower = upper = {lo[i]:g} {SI_UNITS[i]}'
                )
        if lo[0] <= 0.0 or lo[1] <= 0.0:
            raise InvalidDesignSpaceError('k and c must be > 0 over the whole design space')
        if lo[2] <= self.fixed.l2:
            raise InvalidDesignSpaceError(
                f'L lower bound {lo[2]:g} m must exceed l2 = {self.fixed.l2:g} m (l1 = L - l2 > 0)'
            )

    @property
    def xl(self) -> np.ndarray:
        """Lower bounds as an array [k, c, L]."""
        return np.array(self.lower)

    @property
    def xu(self) -> np.ndarray:
        """Upper bounds as an array [k, c, L]."""
        return np.array(self.upper)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Map SI designs (..., 3) to [0, 1]^3."""
        return (np.asarray(x, float) - self.xl) / (self.xu - self.xl)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map [0, 1]^3 points (..., 3) to SI designs."""
        return self.xl + np.asarray(u, float) * (self.xu - self.xl)

    def contains(self, x: np.ndarray, rtol: float = 1e-12) -> np.ndarray:
        """Boolean mask of designs inside the box (with a relative tolerance)."""
        x = np.asarray(x, float)
        tol = rtol * (self.xu - self.xl)
        return np.all((x >= self.xl - tol) & (x <= self.xu + tol), axis=-1)

    def l1(self, L: np.ndarray) -> np.ndarray:
        """Upper shoe distance l1 = L - l2 [m]."""
        return np.asarray(L, float) - self.fixed.l2


def check_designs(x: np.ndarray) -> np.ndarray:
    """Return designs as an (n, 3) float array; raise on wrong shape or non-finite values."""
    arr = np.atleast_2d(np.asarray(x, dtype=float))
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidDesignSpaceError(f'designs must have shape (n, 3) [k, c, L], got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise InvalidDesignSpaceError('designs contain non-finite values')
    return arr


def to_paper_units(x: np.ndarray) -> np.ndarray:
    """SI designs (..., 3) to the paper's basis (k in kN/m)."""
    return np.asarray(x, float) * PAPER_UNIT_SCALE


def from_paper_units(x: np.ndarray) -> np.ndarray:
    """Designs in the paper's basis (k in kN/m) to SI."""
    return np.asarray(x, float) / PAPER_UNIT_SCALE
