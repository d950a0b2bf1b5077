"""Identify the car's guide system and the rail from a recorded ride (output-only, ROS-free).

Given the car's mass ``m``, inertia ``J`` and shoe positions ``l1``, ``l2`` (known from drawings),
a recording of one or more runs (bag, EVA-625 export or CSV, read by hsehv_analysis) gives:

1. the constant-speed region of every run (ISO 18738-1 boundaries 1-2) and its speed (the
   integrated vertical acceleration);
2. the Welch PSD of the side-to-side acceleration there, and the sensor noise floor from the
   samples at rest;
3. output-only modes: the two strongest resonance peaks with half-power damping, and from them
   ``k`` and ``c`` through the coupled eigenproblem (``f_i = g_i sqrt(k)`` with ``g_i`` the
   coupled eigenfrequencies at unit stiffness; ``zeta_i = c omega_i / (2 k)`` because C = (c/k) K);
4. the refined ``k``, ``c`` and the rail PSD, fitted together: the model's acceleration PSD
   ``2 |H(f; k, c)|^2 S_n(f / v) / v + noise`` (:mod:`hsehv_sim.response`; its poles are the
   coupled modes) smeared by the Welch window, against the measured PSD of every run (Whittle
   likelihood), with ``log S_n`` a polynomial in ``log n``; started from step 3 and from a
   coarse grid, so that the coloured rail input and the shoe lead/lag notches do not bias the
   modes as they bias the peaks;
5. the rail irregularity spectrum seen by the shoes, ``S_n(n) = v (P(f) - noise) / (2 |H(f)|^2)``
   at ``n = f / v``, where the transfer function is not in a notch and the signal is above the noise;
6. ``fit``: the identified car simulated under rails drawn from that PSD (several seeds) against
   the measured spectrum, as the R^2 of the log spectra and the rms difference in dB.

Assumptions: a linear 2-DOF car (the simulator's model), shoe stiffness and damping equal at the
four shoes, both rails statistically alike and independent, constant speed between boundaries 1
and 2, white sensor noise. A result that cannot be trusted has ``trusted = False`` and says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import optimize, signal

from hsehv_analysis.errors import AnalysisError
from hsehv_analysis.iso.analysis import AnalysisOptions, analyse
from hsehv_analysis.recordings.recording import Recording
from hsehv_analysis.recordings.sources import SourceOptions, open_chunks
from hsehv_core.units import MG
from hsehv_opt.errors import InvalidInputError, OptimiserError
from hsehv_sim.car import CarParameters
from hsehv_sim.frequencies import (
    coupled_frequencies,
    damped_modes,
    decoupled_frequencies,
)
from hsehv_sim.motion import ConstantSpeed, JerkLimitedTrip
from hsehv_sim.rail import GuideRailProfile
from hsehv_sim.response import rail_transfer
from hsehv_sim.trip import simulate_trip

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


def load_recording(path: str | Path, topic: str | None = None):
    """Read a whole recording into one hsehv_analysis Recording (bag, EVA-625 export, CSV)."""
    try:
        chunks, rate, _ = open_chunks(path, SourceOptions(topic=topic or None))
        parts = [c for c in chunks if len(c)]
    except AnalysisError as exc:
        raise IdentificationError(str(exc)) from exc
    if not parts:
        raise IdentificationError(f'{path}: no samples')
    cat = lambda name: np.concatenate([getattr(c, name) for c in parts])
    return Recording(
        times=cat('times'),
        x=cat('x'),
        y=cat('y'),
        z=cat('z'),
        source=str(path),
        sample_rate=rate or parts[0].sample_rate,
        origin=parts[0].origin,
    )


def run_spectra(rec, options: IdentifyOptions) -> tuple[list[RunSpectrum], float, str, list[str]]:
    """Constant-speed PSD of every usable run, the noise floor and warnings."""

    try:
        runs = analyse(rec, AnalysisOptions(keep_traces=True))
    except AnalysisError as exc:
        raise IdentificationError(str(exc)) from exc
    fs = float(rec.sample_rate)
    if fs < 4.0 * options.band[1]:
        raise IdentificationError(f'sample rate {fs:g} Hz is too low for a band up to {options.band[1]:g} Hz')
    t_rel = rec.times - rec.origin
    warnings: list[str] = []
    spectra: list[RunSpectrum] = []
    busy = np.zeros(t_rel.size, bool)
    for run in runs:
        b = run.boundaries.times
        busy |= (t_rel >= b[0] - 0.5) & (t_rel <= b[3] + 3.0)
        t1, t2 = b[1], b[2]
        if t2 - t1 < options.min_cruise:
            warnings.append(
                f'run {run.index}: constant speed for {t2 - t1:.1f} s only (< {options.min_cruise:g} s): '
                'not used'
            )
            continue
        tr = run.traces
        cruise = (tr.t >= t1) & (tr.t <= t2)
        vel = tr.vel[cruise]
        v = float(np.mean(vel))
        if abs(v) <= 0.0 or np.std(vel) > 0.05 * abs(v):
            warnings.append(f'run {run.index}: speed not constant between boundaries 1 and 2: not used')
            continue
        sel = (t_rel >= t1) & (t_rel <= t2)
        y = rec.y[sel]
        nper = int(min(round(options.segment * fs), y.size // 2))
        if nper < 4.0 * fs:
            warnings.append(f'run {run.index}: Welch segments of {nper / fs:.1f} s, coarse resolution')
        f, p = signal.welch(y, fs=fs, nperseg=nper, detrend='linear')
        band = (f >= options.band[0]) & (f <= options.band[1])
        segs = 2.0 * y.size / nper - 1.0
        m = run.motion
        spectra.append(
            RunSpectrum(
                run_index=run.index,
                speed=v,
                start=t1,
                duration=t2 - t1,
                f=f[band],
                psd=p[band],
                segments=segs,
                nperseg=nper,
                sample_rate=fs,
                max_pkpk=float(run.vibration['y'].pp.max_pkpk),
                motion={
                    'v_max': float(m.v_max),
                    'a_max': float(m.a_max),
                    'jerk_max': float(m.jerk_max),
                    'travel': float(abs(tr.vel).sum() / fs) if tr.vel.size else 0.0,
                    'direction': 1.0 if v > 0 else -1.0,
                },
            )
        )
    if not spectra:
        raise IdentificationError(
            'no run with a constant-speed region long enough to identify the car'
            + (f' ({"; ".join(warnings)})' if warnings else '')
        )
    rest = ~busy
    if np.count_nonzero(rest) >= 1.0 * fs:
        y0 = rec.y[rest]
        f0, p0 = signal.welch(y0 - np.mean(y0), fs=fs, nperseg=int(min(1.0 * fs, y0.size)))
        hi = f0 >= min(options.band[0], 1.0)
        noise = float(np.median(p0[hi]))
        source = f'median PSD of {np.count_nonzero(rest) / fs:.1f} s at rest'
    else:
        f_all = spectra[0].f
        noise = float(np.median(spectra[0].psd[f_all >= 0.8 * options.band[1]]))
        source = f'median PSD of the run above {0.8 * options.band[1]:g} Hz (no rest samples)'
        warnings.append('less than 1 s at rest: noise floor taken from the top of the band')
    return spectra, noise, source, warnings


# --- model -------------------------------------------------------------------------------------


class _RunModel:
    """Expected Welch PSD of one run: the model PSD smeared by the window's spectral kernel."""

    OVERSAMPLE = 8
    HALF = 4  # kernel half width in bins

    def __init__(self, run: RunSpectrum, car: CarParameters, point: float, joint_spacing: float):

        self.run = run
        df = run.sample_rate / run.nperseg
        ov = self.OVERSAMPLE
        half = self.HALF * ov
        win = signal.get_window('hann', run.nperseg)
        w2 = np.abs(np.fft.fft(win, ov * run.nperseg)) ** 2
        kern = np.concatenate([w2[-half:], w2[: half + 1]])
        self.kernel = kern / kern.sum()
        self.fine = run.f[0] + df / ov * np.arange(-half, (run.f.size - 1) * ov + half + 1)
        self.fine = np.maximum(self.fine, 1e-3)
        self.v = abs(run.speed)
        self.x = np.log(self.fine / self.v / N_REF)
        self.car = car
        self.point = point
        n = self.fine / self.v
        # one-sided PSD of sections of length L off line by independent offsets, per unit step
        # variance (steps rms^2 = 2 offset variance): L sinc^2(n L)
        self.joint_shape = joint_spacing * np.sinc(n * joint_spacing) ** 2 if joint_spacing > 0 else 0.0 * n

    def h2(self, k: float, c: float, f: np.ndarray | None = None) -> np.ndarray:
        """|H|^2 from the rail to the measured point at frequencies f [Hz] (default: the fine grid)."""
        car = self.car
        h = rail_transfer(
            self.fine if f is None else f,
            k=k,
            c=c,
            m=car.m,
            J=car.J,
            l1=car.l1,
            l2=car.l2,
            speed=self.run.speed,
            point=self.point,
        )
        return np.abs(h) ** 2

    def expected(self, k: float, c: float, coef: np.ndarray, noise: float, joint2: float = 0.0) -> np.ndarray:
        s_n = np.exp(np.polyval(coef[::-1], self.x)) + joint2 * self.joint_shape
        fine = 2.0 * self.h2(k, c) * s_n / self.v
        smeared = np.convolve(fine, self.kernel, mode='valid')[:: self.OVERSAMPLE]
        return smeared[: self.run.f.size] + noise

    def plain(self, k: float, c: float) -> np.ndarray:
        """2 |H|^2 / v at the run's own frequencies (no smearing)."""
        return 2.0 * self.h2(k, c, self.run.f) / self.v


def _whittle_residuals(models: list[_RunModel], k, c, coef, noise, joint2=0.0) -> np.ndarray:
    out = []
    for mod in models:
        e = mod.expected(k, c, coef, noise, joint2)
        r = mod.run.psd / e
        dev = 2.0 * mod.run.segments * np.maximum(r - 1.0 - np.log(r), 0.0)
        out.append(np.sign(r - 1.0) * np.sqrt(dev))
    return np.concatenate(out)


def _initial_coefficients(models: list[_RunModel], k, c, noise, degree: int) -> np.ndarray:
    """log S_n by linear least squares on log((P - noise) / (2 |H|^2 / v)), bins above the noise."""
    xs, ys = [], []
    for mod in models:
        p = mod.run.psd - noise
        ok = p > noise
        if np.count_nonzero(ok) < degree + 2:
            ok = mod.run.psd > 0
            p = mod.run.psd
        xs.append(np.log(mod.run.f[ok] / mod.v / N_REF))
        ys.append(np.log(p[ok] / np.maximum(mod.plain(k, c)[ok], 1e-300)))
    x, y = np.concatenate(xs), np.concatenate(ys)
    a = np.vander(x, degree + 1, increasing=True)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    return coef, float(np.mean((a @ coef - y) ** 2))


def output_only_modes(run: RunSpectrum, noise: float, max_modes: int = 2) -> list[dict[str, float]]:
    """The strongest resonance peaks of a measured PSD with their half-power damping ratios."""

    f, p = run.f, run.psd
    smooth = np.convolve(p, np.ones(3) / 3.0, mode='same')
    peaks, _ = signal.find_peaks(smooth, prominence=0.0)
    if peaks.size == 0:
        return []
    order = np.argsort(smooth[peaks] - np.maximum(noise, 0.0))[::-1]
    out = []
    for i in peaks[order]:
        top = smooth[i]
        if top < 3.0 * noise:
            continue
        half = top / 2.0
        lo = i
        while lo > 0 and smooth[lo] > half:
            lo -= 1
        hi = i
        while hi < f.size - 1 and smooth[hi] > half:
            hi += 1
        f_lo = np.interp(half, [smooth[lo], smooth[lo + 1]], [f[lo], f[lo + 1]]) if lo < i else f[lo]
        f_hi = np.interp(half, [smooth[hi], smooth[hi - 1]], [f[hi], f[hi - 1]]) if hi > i else f[hi]
        df = f[1] - f[0]
        out.append(
            {
                'f_hz': float(f[i]),
                'zeta': float(max(f_hi - f_lo, df) / (2.0 * f[i])),
                'resolution_hz': float(df),
            }
        )
        if len(out) == max_modes:
            break
    return sorted(out, key=lambda m: m['f_hz'])


def stiffness_from_modes(modes: list[dict[str, float]], car: CarParameters) -> dict[str, float]:
    """k and c from modal frequencies and damping ratios through the coupled eigenproblem.

    The coupled eigenfrequencies scale as sqrt(k): f_i = g_i sqrt(k) with g_i those at k = 1 N/m;
    peaks are matched to the mode whose g_i ratio fits, and k is their least-squares value. With
    C = (c/k) K every mode has zeta_i = (c / k) omega_i / 2, so c = 2 k zeta_i / omega_i (mean)."""
    if not modes:
        return {}
    g1, g2 = (float(v) for v in coupled_frequencies(1.0, car.l1, car.l2, m=car.m, J=car.J))
    freqs = [m['f_hz'] for m in modes]
    if len(freqs) >= 2:
        pair = (modes[0], modes[1])
        gs = (g1, g2)
        # the two peaks far from the mode ratio g2/g1: use the stronger one as the first mode
        if not 0.6 < (freqs[1] / freqs[0]) / (g2 / g1) < 1.6:
            pair, gs = (modes[0],), (g1,)
    else:
        pair, gs = (modes[0],), (g1,)
    fs = np.array([m['f_hz'] for m in pair])
    g = np.array(gs)
    k = float((g @ fs / (g @ g)) ** 2)
    ratios = [2.0 * k * m['zeta'] / (2.0 * np.pi * m['f_hz']) for m in pair]
    return {'k_n_m': k, 'c_n_s_m': float(np.mean(ratios)), 'modes_used': len(pair)}


def identify(
    source,
    *,
    m: float,
    J: float,
    l1: float,
    l2: float,
    topic: str | None = None,
    options: IdentifyOptions | None = None,
) -> Identification:
    """Identify k, c and the rail PSD from a recording (path or hsehv_analysis Recording)."""

    options = (options or IdentifyOptions()).validate()
    for name, value in (('m', m), ('J', J), ('l1', l1), ('l2', l2)):
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0.0:
            raise InvalidInputError(f'{name} must be a finite number > 0, got {value!r}')
    rec = load_recording(source, topic) if isinstance(source, (str, Path)) else source
    spectra, noise, noise_source, warnings = run_spectra(rec, options)
    base = CarParameters(m=float(m), J=float(J), k=1.0e5, c=1.0e3, l1=float(l1), l2=float(l2)).validate()
    models = [_RunModel(r, base, options.point, float(options.joint_spacing)) for r in spectra]
    with_joints = options.joint_spacing > 0
    longest = max(spectra, key=lambda r: r.duration)
    deg = int(options.poly_degree)

    # 3. output-only modes and k, c from them through the coupled eigenproblem
    oo_modes = output_only_modes(longest, noise)
    from_modes = stiffness_from_modes(oo_modes, base)

    # 4. refined fit: starts from the modes and from the best points of a coarse (k, c) grid
    k_lo, k_hi = options.k_range
    c_lo, c_hi = options.c_range
    starts = []
    if from_modes:
        km = min(max(from_modes['k_n_m'], k_lo * 1.01), k_hi / 1.01)
        cm = min(max(from_modes['c_n_s_m'], c_lo * 1.01), c_hi / 1.01)
        starts.append((km, cm))
    grid = []
    for kg in np.geomspace(k_lo, k_hi, 36):
        for cg in np.geomspace(c_lo, c_hi, 12):
            _, mse = _initial_coefficients(models, kg, cg, noise, deg)
            grid.append((mse, kg, cg))
    grid.sort()
    starts += [(kg, cg) for _, kg, cg in grid[:4]]

    def unpack(theta):
        j2 = math.exp(theta[2]) if with_joints else 0.0
        return math.exp(theta[0]), math.exp(theta[1]), j2, np.asarray(theta[2 + with_joints :])

    def resid(theta):
        k, c, j2, coef = unpack(theta)
        return _whittle_residuals(models, k, c, coef, noise, j2)

    j_bounds = ([math.log(1e-14)], [math.log(1e-5)]) if with_joints else ([], [])
    lower = [math.log(k_lo), math.log(c_lo)] + j_bounds[0] + [-np.inf] * (deg + 1)
    upper = [math.log(k_hi), math.log(c_hi)] + j_bounds[1] + [np.inf] * (deg + 1)
    best = None
    for k0, c0 in starts:
        coef0, _ = _initial_coefficients(models, k0, c0, noise, deg)
        for j0 in (1e-12, 1e-8) if with_joints else (None,):
            theta0 = np.concatenate([[math.log(k0), math.log(c0)], [math.log(j0)] if j0 else [], coef0])
            try:
                res = optimize.least_squares(
                    resid, theta0, bounds=(lower, upper), method='trf', x_scale='jac', max_nfev=300
                )
            except (ValueError, FloatingPointError):
                continue
            if np.isfinite(res.cost) and (best is None or res.cost < best.cost):
                best = res
    if best is None:
        raise IdentificationError('the spectrum fit did not converge')
    k, c, joint2, coef = unpack(best.x)
    # covariance of log k, log c: Gauss-Newton, scaled by the reduced deviance (model misfit) and by
    # 2 for the correlation of neighbouring Welch bins (Hann window, 50 % overlap)
    jac = best.jac
    dof = max(1, jac.shape[0] - jac.shape[1])
    scale = max(1.0, 2.0 * best.cost / dof) * 2.0
    try:
        cov = np.linalg.inv(jac.T @ jac) * scale
        k_rel, c_rel = (float(math.sqrt(max(cov[i, i], 0.0))) for i in (0, 1))
    except np.linalg.LinAlgError:
        k_rel = c_rel = float('inf')
    car = CarParameters(m=float(m), J=float(J), k=k, c=c, l1=float(l1), l2=float(l2)).validate()
    modes = [
        {
            'f_hz': md.damped_hz,
            'undamped_hz': md.undamped_hz,
            'zeta': md.damping_ratio,
            'f_std_hz': 0.5 * k_rel * md.undamped_hz,
        }
        for md in damped_modes(car)
    ]
    f1c, f2c = (float(v) for v in coupled_frequencies(k, l1, l2, m=m, J=J))
    f1d, f2d = (float(v) for v in decoupled_frequencies(k, l1, l2, m=m, J=J))

    trusted = True
    for name, val, lo, hi in (('k', k, k_lo, k_hi), ('c', c, c_lo, c_hi)):
        if val <= lo * 1.02 or val >= hi / 1.02:
            warnings.append(f'{name} = {val:.4g} lies on its search bound [{lo:g}, {hi:g}]: not identified')
            trusted = False
    if not k_rel <= options.max_k_uncertainty:
        warnings.append(
            f'k uncertain by {100 * k_rel:.1f} % (> {100 * options.max_k_uncertainty:g} %): '
            'record a longer constant-speed run or several runs'
        )
        trusted = False
    if modes and modes[0]['f_hz'] > options.band[1] or (modes and modes[0]['f_hz'] < options.band[0]):
        warnings.append('the first mode lies outside the fitted band')
        trusted = False

    # 5. rail PSD seen by the shoes: inverse of the transfer function
    rail_n, rail_s, model_psd = [], [], []
    for mod in models:
        r = mod.run
        e = mod.expected(k, c, coef, noise, joint2)
        model_psd.append(e)
        plain = mod.plain(k, c)
        # not in a notch of the shoe lead/lag: |H|^2 at least 10 % of its maximum within +-15 %
        env = np.array([plain[(r.f >= 0.85 * fi) & (r.f <= 1.15 * fi)].max() for fi in r.f])
        ok = (r.psd > 2.0 * noise) & (plain > 0.1 * env)
        rail_n.append(r.f[ok] / abs(r.speed))
        rail_s.append((r.psd[ok] - noise) / plain[ok])
    order = np.argsort(np.concatenate(rail_n))
    rail_n_all = np.concatenate(rail_n)[order]
    rail_s_all = np.concatenate(rail_s)[order]
    v_all = [abs(r.speed) for r in spectra]
    rail_band = (options.band[0] / max(v_all), options.band[1] / min(v_all))
    if rail_n_all.size < 5:
        warnings.append('the signal is above the noise floor in too few bins to estimate the rail PSD')
        trusted = False

    ident = Identification(
        k=k,
        c=c,
        k_std=k_rel * k,
        c_std=c_rel * c,
        car=car,
        modes=modes,
        coupled_hz=(f1c, f2c),
        decoupled_hz=(f1d, f2d),
        output_only_modes=oo_modes,
        from_modes=from_modes,
        rail_coefficients=np.asarray(coef, float),
        rail_band=rail_band,
        joint_rms=math.sqrt(joint2),
        joint_spacing=float(options.joint_spacing),
        rail_wavenumber=rail_n_all,
        rail_psd=rail_s_all,
        noise_psd=noise,
        noise_source=noise_source,
        fit=float('nan'),
        fit_db=float('nan'),
        iso_max_pp_measured=max(r.max_pkpk for r in spectra),
        iso_max_pp_simulated=float('nan'),
        runs=spectra,
        trusted=trusted,
        warnings=warnings,
        source=str(getattr(rec, 'source', '')),
        model_psd=model_psd,
    )

    # 6. fit: simulate the identified car over rails drawn from the identified PSD
    _simulated_fit(ident, options)
    if not ident.fit >= options.min_fit:
        ident.warnings.append(
            f'the simulated spectrum reproduces the measured one poorly (R^2 {ident.fit:.2f} '
            f'< {options.min_fit:g})'
        )
        ident.trusted = False
    return ident


def _simulated_fit(ident: Identification, options: IdentifyOptions) -> None:
    """Simulate every run's constant-speed part with the identified car and rail; compare spectra."""

    num, den = 0.0, 0.0
    errs = []
    sims = []
    iso = []
    for r in ident.runs:
        fs = r.sample_rate
        acc = []
        for seed in range(int(options.fit_seeds)):
            rail = ident.rail_profile(seed=1000 + seed, start=-20.0, length=2048.0)
            warm = 5.0
            start = 20.0 if r.speed > 0 else 20.0 + abs(r.speed) * (r.duration + warm) + 10.0
            motion = ConstantSpeed(speed=r.speed, duration=r.duration + warm, start_height=start)
            # sampled at the recording's rate: the band ends far below its Nyquist frequency
            trip = simulate_trip(ident.car, rail=rail, motion=motion, dt=1.0 / fs, point=options.point)
            y = trip.floor_acceleration[round(warm * fs) :]
            rng = np.random.default_rng(seed)
            y = y + rng.normal(0.0, math.sqrt(ident.noise_psd * fs / 2.0), y.size)
            f, p = signal.welch(y, fs=fs, nperseg=min(r.nperseg, y.size // 2), detrend='linear')
            acc.append(np.interp(r.f, f, p))
        sim = np.mean(acc, axis=0)
        sims.append(sim)
        lm, ls = np.log10(r.psd), np.log10(sim)
        num += float(np.sum((ls - lm) ** 2))
        den += float(np.sum((lm - lm.mean()) ** 2))
        errs.append(10.0 * (ls - lm))
    ident.simulated_psd = sims
    ident.fit = 1.0 - num / den if den > 0 else float('nan')
    ident.fit_db = float(np.sqrt(np.mean(np.concatenate(errs) ** 2)))
    # ISO max pk-pk of a whole trip like the longest run, over the identified random rail

    r = max(ident.runs, key=lambda q: q.duration)
    mo = r.motion
    travel = abs(r.speed) * r.duration + (abs(r.speed) ** 2 / max(mo['a_max'], 0.1))
    for seed in range(int(options.fit_seeds)):
        trip_motion = JerkLimitedTrip(
            travel=travel,
            speed=abs(r.speed),
            acceleration=max(mo['a_max'], 0.1),
            jerk=max(mo['jerk_max'], 0.1),
            start_height=20.0,
        )
        trip = simulate_trip(
            ident.car,
            rail=ident.rail_profile(seed=2000 + seed, length=travel + 60.0),
            motion=trip_motion,
            dt=1.0 / 256.0,
            point=options.point,
        )
        t = trip.t
        rec = Recording(
            times=t,
            x=np.zeros_like(t),
            y=trip.floor_acceleration,
            z=trip.vertical_acceleration,
            sample_rate=256.0,
            source='identified car',
        )
        iso.append(float(analyse(rec)[0].vibration['y'].pp.max_pkpk))
    ident.iso_max_pp_simulated = float(np.mean(iso))
