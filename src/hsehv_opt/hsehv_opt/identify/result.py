"""What the identification returns and its options: :class:`Identification`, :class:`IdentifyOptions`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hsehv_core.units import MG
from hsehv_opt.errors import InvalidInputError, OptimiserError
from hsehv_sim.car import CarParameters
from hsehv_sim.rail import GuideRailProfile

N_REF = 0.4
"""Reference spatial frequency of the rail PSD polynomial [cycles/m] (2.5 m wavelength)."""


class IdentificationError(OptimiserError):
    """The recording cannot be used for identification (no constant-speed run, too short, ...)."""


@dataclass(frozen=True)
class IdentifyOptions:
    """Settings of the identification (SI units)."""

    band: tuple[float, float] = (0.7, 15.0)
    """Frequency band of the fit [Hz]."""
    segment: float = 8.0
    """Welch segment length [s] (shorter if the run is short)."""
    min_cruise: float = 8.0
    """Shortest constant-speed region used [s]."""
    poly_degree: int = 2
    """Degree of the polynomial of log rail PSD in log wavenumber."""
    joint_spacing: float = 5.0
    """Rail length between joints [m]: the fit adds the PSD of random steps there; 0: no joint term."""
    k_range: tuple[float, float] = (2.0e4, 5.0e6)
    """Search range of the shoe stiffness [N/m]."""
    c_range: tuple[float, float] = (20.0, 5.0e4)
    """Search range of the shoe damping [N s/m]."""
    fit_seeds: int = 3
    """Rail realisations simulated for ``fit``."""
    max_k_uncertainty: float = 0.05
    """Relative standard uncertainty of k above which the result is not trusted [1]."""
    min_fit: float = 0.6
    """R^2 of the log spectra below which the result is not trusted [1]."""
    point: float = 0.0
    """Height of the sensor above the car's mass centre [m]."""

    def validate(self) -> IdentifyOptions:
        lo, hi = self.band
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise InvalidInputError(f'band must be 0 < low < high [Hz], got {self.band!r}')
        for name in ('segment', 'min_cruise'):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v <= 0.0:
                raise InvalidInputError(f'{name} must be > 0 [s], got {v!r}')
        if not 1 <= int(self.poly_degree) <= 5:
            raise InvalidInputError(f'poly_degree must be 1..5, got {self.poly_degree!r}')
        for name in ('k_range', 'c_range'):
            a, b = getattr(self, name)
            if not (math.isfinite(a) and math.isfinite(b) and 0.0 < a < b):
                raise InvalidInputError(f'{name} must be 0 < low < high, got {(a, b)!r}')
        if not math.isfinite(self.joint_spacing) or self.joint_spacing < 0.0:
            raise InvalidInputError(f'joint_spacing must be >= 0 [m], got {self.joint_spacing!r}')
        if int(self.fit_seeds) < 1:
            raise InvalidInputError('fit_seeds must be >= 1')
        if not math.isfinite(self.point):
            raise InvalidInputError('point must be finite')
        return self


@dataclass
class RunSpectrum:
    """The constant-speed part of one run and its side-to-side acceleration PSD."""

    run_index: int
    speed: float
    """Mean vertical speed between boundaries 1 and 2, + up [m/s]."""
    start: float
    """Boundary 1, from the source's first sample [s]."""
    duration: float
    """Boundary 2 - boundary 1 [s]."""
    f: np.ndarray
    """Frequencies of the band [Hz]."""
    psd: np.ndarray
    """Welch PSD [(m/s^2)^2/Hz] at f."""
    segments: float
    """Equivalent number of averaged segments (Welch, 50 % overlap) [1]."""
    nperseg: int
    sample_rate: float
    max_pkpk: float
    """ISO 18738 max peak-to-peak of the Wd-weighted y acceleration of the run [m/s^2]."""
    motion: dict[str, float] = field(default_factory=dict)


@dataclass
class Identification:
    """Result of :func:`identify`."""

    k: float
    """Identified guide-shoe stiffness [N/m]."""
    c: float
    """Identified guide-shoe damping [N s/m]."""
    k_std: float
    """Standard uncertainty of k [N/m] (fit covariance)."""
    c_std: float
    """Standard uncertainty of c [N s/m]."""
    car: CarParameters
    modes: list[dict[str, float]]
    """Damped modes of the identified model: f_hz (damped), undamped_hz, zeta, f_std_hz."""
    coupled_hz: tuple[float, float]
    """Undamped coupled eigenfrequencies at the identified k [Hz]."""
    decoupled_hz: tuple[float, float]
    """Paper eq 17 at the identified k, for comparison [Hz]."""
    output_only_modes: list[dict[str, float]]
    """Resonance peaks of the measured PSD: f_hz, zeta (half power), for comparison."""
    from_modes: dict[str, float]
    """k, c from the output-only modes through the coupled eigenproblem (the fit's start)."""
    rail_coefficients: np.ndarray
    """log S_n = sum a_j log(n / N_REF)^j [ln(m^2/(cycle/m))]."""
    rail_band: tuple[float, float]
    """Spatial frequencies the rail PSD was identified over [cycles/m]."""
    joint_rms: float
    """Rms step at the rail joints, from the fit's joint term [m] (0 without it)."""
    joint_spacing: float
    """Rail length between joints assumed by the joint term [m] (0: none)."""
    rail_wavenumber: np.ndarray
    """Spatial frequencies of the measured rail PSD (inverse of the transfer function) [cycles/m]."""
    rail_psd: np.ndarray
    """Rail irregularity PSD seen by the shoes, per rail [m^2/(cycle/m)]."""
    noise_psd: float
    """Sensor noise floor of the y axis [(m/s^2)^2/Hz]."""
    noise_source: str
    fit: float
    """R^2 of the log PSD, simulated (identified car and rail) against measured [1]; 1 = exact."""
    fit_db: float
    """Rms difference of the simulated and measured PSD over the band [dB]."""
    iso_max_pp_measured: float
    """Max ISO peak-to-peak (y, Wd) of the measured runs [m/s^2]."""
    iso_max_pp_simulated: float
    """The same of the identified car over the identified random rail, mean of the seeds [m/s^2]."""
    runs: list[RunSpectrum]
    trusted: bool
    warnings: list[str]
    source: str = ''
    model_psd: list[np.ndarray] = field(default_factory=list)
    """Fitted model PSD of each run at its f [(m/s^2)^2/Hz]."""
    simulated_psd: list[np.ndarray] = field(default_factory=list)
    """Mean PSD of the simulated rides of each run at its f [(m/s^2)^2/Hz]."""

    @property
    def speed(self) -> float:
        """|speed| of the longest run [m/s]."""
        return abs(max(self.runs, key=lambda r: r.duration).speed)

    def rail_model_psd(self, n, joints: bool = True) -> np.ndarray:
        """The fitted rail PSD [m^2/(cycle/m)] at ``n`` [cycles/m]: the smooth part, plus the
        joints' term if ``joints`` (0 outside :attr:`rail_band`)."""
        n = np.asarray(n, dtype=float)
        x = np.log(np.where(n > 0, n, 1.0) / N_REF)
        val = np.exp(np.polyval(self.rail_coefficients[::-1], x))
        if joints and self.joint_spacing > 0:
            val = val + self.joint_rms**2 * self.joint_spacing * np.sinc(n * self.joint_spacing) ** 2
        return np.where((n >= self.rail_band[0]) & (n <= self.rail_band[1]), val, 0.0)

    def rail_table(self, points: int = 48) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(wavenumbers, PSD) tabulating the smooth part of the fitted rail PSD over its band."""
        n = np.geomspace(self.rail_band[0], self.rail_band[1], points)
        return tuple(float(v) for v in n), tuple(float(v) for v in self.rail_model_psd(n, joints=False))

    def rail_profile(self, seed: int, **kwargs):
        """A random rail realisation with the identified PSD: the smooth part (band-limited to the
        identified band) and random steps of the identified rms at the joints, for simulation."""

        n, s = self.rail_table()
        opts = {
            'joint_rms': self.joint_rms,
            'joint_spacing': self.joint_spacing or 5.0,
            'wavelength_min': min(0.25, 1.0 / n[-1]),
            'wavelength_max': max(100.0, 1.0 / n[0]),
        }
        opts.update(kwargs)
        return GuideRailProfile(psd_wavenumbers=n, psd_values=s, seed=int(seed), **opts)

    def as_dict(self) -> dict:
        """Plain JSON-able summary, SI units (suffixes name them)."""
        n_tab, s_tab = self.rail_table(24)
        return {
            'source': self.source,
            'trusted': self.trusted,
            'warnings': list(self.warnings),
            'car': {'m_kg': self.car.m, 'J_kg_m2': self.car.J, 'l1_m': self.car.l1, 'l2_m': self.car.l2},
            'k_n_m': self.k,
            'k_std_n_m': self.k_std,
            'c_n_s_m': self.c,
            'c_std_n_s_m': self.c_std,
            'modes': self.modes,
            'coupled_hz': list(self.coupled_hz),
            'decoupled_eq17_hz': list(self.decoupled_hz),
            'output_only_modes': self.output_only_modes,
            'from_modes': self.from_modes,
            'rail': {
                'note': 'PSD of the deviation of each rail seen by the shoes (both rails alike and '
                'independent), one-sided, against spatial frequency',
                'wavenumber_cycles_per_m': self.rail_wavenumber.tolist(),
                'psd_m2_per_cycle_per_m': self.rail_psd.tolist(),
                'model_wavenumber_cycles_per_m': list(n_tab),
                'model_psd_m2_per_cycle_per_m': list(s_tab),
                'band_cycles_per_m': list(self.rail_band),
                'rms_in_band_mm': 1e3 * self.rail_rms(),
                'joint_step_rms_mm': 1e3 * self.joint_rms,
                'joint_spacing_m': self.joint_spacing,
            },
            'noise_psd_m2_s4_hz': self.noise_psd,
            'noise_source': self.noise_source,
            'noise_rms_mg': math.sqrt(self.noise_psd * 0.5 * self.runs[0].sample_rate) / MG,
            'fit': self.fit,
            'fit_db': self.fit_db,
            'iso_max_pp_measured_m_s2': self.iso_max_pp_measured,
            'iso_max_pp_simulated_m_s2': self.iso_max_pp_simulated,
            'runs': [
                {
                    'run': r.run_index,
                    'speed_m_s': r.speed,
                    'constant_speed_s': r.duration,
                    'segments': r.segments,
                    'iso_max_pp_m_s2': r.max_pkpk,
                }
                for r in self.runs
            ],
        }

    def rail_rms(self) -> float:
        """Rms deviation of one rail in the identified band [m] (fitted PSD)."""
        n = np.geomspace(self.rail_band[0], self.rail_band[1], 2000)
        return float(math.sqrt(np.trapezoid(self.rail_model_psd(n, joints=False), n)))


# --- reading -----------------------------------------------------------------------------------
