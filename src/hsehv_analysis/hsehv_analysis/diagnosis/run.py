"""Diagnosis of one run: spectrum and its peaks, events, jolts, modes (:func:`diagnose_run`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy import signal

from hsehv_analysis.diagnosis.modal import Mode, estimate_modes
from hsehv_analysis.diagnosis.options import (
    AXES,
    DRIFT_WARN_FRACTION,
    HORIZONTAL,
    MIN_SPECTRUM_S,
    DiagnosisOptions,
)
from hsehv_analysis.iso.analysis import RunResult
from hsehv_analysis.iso.kinematics import distance, integrate
from hsehv_analysis.iso.vibration import half_cycle_peaks

FloatArray = npt.NDArray[np.float64]


@dataclass
class SpectrumPeak:
    """One spectral peak."""

    f_hz: float
    amplitude: float
    """Equivalent sine amplitude [m/s^2]."""


@dataclass
class AxisSpectrum:
    """Welch PSD of one axis and its peaks."""

    axis: str
    f: FloatArray
    """Frequencies [Hz]."""
    psd: FloatArray
    """One-sided PSD [(m/s^2)^2/Hz]."""
    peaks: list[SpectrumPeak]
    band: tuple[float, float]
    """Band the peaks were searched in [Hz]."""


@dataclass
class Event:
    """One weighted peak-to-peak value at or above the threshold."""

    axis: str
    t_s: float
    """Time from the source's first sample [s]."""
    height_m: float
    """Car position from the run's start floor, + up [m]."""
    pkpk: float
    """Weighted peak-to-peak [m/s^2]."""
    cause: str = 'unknown'
    snr: float = math.inf
    """Peak-to-peak in robust standard deviations of the axis's weighted signal (its noise floor) [1]."""


@dataclass
class Jolt:
    """One transient of the high-passed unweighted acceleration."""

    axis: str
    t_s: float
    height_m: float
    amplitude: float
    """Peak of the high-passed acceleration [m/s^2]."""
    snr: float
    """Peak in robust standard deviations [1]."""
    cause: str = 'unknown'


@dataclass
class RunDiagnostics:
    """Diagnosis of one run."""

    index: int
    source: str
    direction: int
    """+1 up, -1 down."""
    travel_m: float
    """Signed travel from boundary 0 to 3 [m]."""
    speed_m_s: float
    """V95 of the constant-speed region [m/s] (max speed when there is none)."""
    end_stamp: float
    """Time of boundary 3 in the source clock [s]."""
    spectrum: dict[str, AxisSpectrum]
    spectrum_window_s: tuple[float, float] | None
    spectrum_resolution_hz: float | None
    events: list[Event]
    event_thresholds: dict[str, float]
    """Threshold per axis [m/s^2]."""
    jolts: list[Jolt]
    modes: list[Mode]
    warnings: list[str]
    velocity_drift_m_s: float
    """End velocity before drift removal [m/s] (0 for an ideal sensor)."""
    heights_reliable: bool
    start_height_m: float = 0.0
    """Hoistway height of the start floor, set by diagnose_lift [m]."""
    noise_floors: dict[str, float] = field(default_factory=dict)
    """Robust standard deviation (1.4826 MAD) of the weighted signal between boundaries 1 and 2, per
    axis [m/s^2]."""
    event_min_snr: dict[str, float] = field(default_factory=dict)
    """Signal-to-noise ratio an event needs, per axis [1] (:func:`event_min_snr`)."""
    sample_rate: float = 0.0
    t: FloatArray | None = None
    height: FloatArray | None = None
    weighted: dict[str, FloatArray] = field(default_factory=dict)
    """Traces for the figures (times from the first sample, heights from the start floor)."""
    constant_speed: dict[str, FloatArray] = field(default_factory=dict)
    """Unweighted horizontal acceleration between boundaries 1 and 2, for the modes of the lift."""


def _present(run: RunResult, axes: tuple[str, ...] = AXES) -> list[str]:
    """Axes of the run that hold data (absent axes are reported by the analysis)."""
    return [a for a in axes if a in run.vibration and getattr(run.vibration[a], 'present', True)]


def _spectrum(
    run: RunResult, options: DiagnosisOptions, warnings: list[str]
) -> tuple[dict[str, AxisSpectrum], tuple[float, float] | None, float | None]:
    tr = run.traces
    assert tr is not None
    fs = run.sample_rate
    i0, i1, i2, i3 = run.boundaries.indices
    n = i2 - i1 + 1
    if n < MIN_SPECTRUM_S * fs:
        warnings.append(
            f'spectrum: constant-speed region {n / fs:.2f} s shorter than {MIN_SPECTRUM_S:g} s: no spectrum'
        )
        return {}, None, None
    nper = min(int(round(options.spectrum_segment_s * fs)), n)
    if nper > n // 2 and n < 2 * options.spectrum_segment_s * fs:
        nper = n // 2
    df = fs / nper
    lo, hi = options.spectrum_band
    nyq = 0.5 * fs
    if hi > nyq:
        warnings.append(f'spectrum: upper band edge capped at the Nyquist frequency {nyq:g} Hz')
        hi = nyq
    lo_eff = max(lo, 2.0 * df)
    if lo_eff > lo + 1e-9:
        warnings.append(
            f'spectrum: peaks below {lo_eff:.2f} Hz not resolved ({nper / fs:.2f} s segments, '
            f'{df:.3f} Hz resolution)'
        )
    out: dict[str, AxisSpectrum] = {}
    for axis in _present(run):
        data = tr.raw[axis][i1 : i2 + 1]
        f, p = signal.welch(data, fs, window='hann', nperseg=nper, noverlap=nper // 2, detrend='constant')
        band = (f >= lo) & (f <= hi)
        search = np.nonzero((f >= lo_eff) & (f < hi))[0]
        peaks: list[SpectrumPeak] = []
        if search.size >= 3:
            idx, _ = signal.find_peaks(p[search[0] : search[-1] + 1], distance=3)
            idx = idx + search[0]
            amps = []
            for k in idx:
                power = float(np.sum(p[max(0, k - 2) : k + 3]) * df)
                amps.append(math.sqrt(2.0 * power))
            order = np.argsort(amps)[::-1][: options.n_peaks]
            peaks = [SpectrumPeak(float(f[idx[j]]), float(amps[j])) for j in order]
        out[axis] = AxisSpectrum(axis, f[band], p[band], peaks, (float(lo_eff), float(hi)))
    t_rel = tr.t
    return out, (float(t_rel[i1]), float(t_rel[i2])), float(df)


def event_min_snr(n_windows: int, false_alarm: float) -> float:
    """Signal-to-noise ratio (pk-pk over the robust standard deviation sigma of the weighted signal)
    an event needs so that Gaussian noise gives one among ``n_windows`` pk-pk values with probability
    ``false_alarm``.

    The half-cycle peaks of narrow-band Gaussian noise are Rayleigh distributed, a pk-pk is about
    twice a peak: P(pk-pk > k sigma) = exp(-k^2 / 8), so k = sqrt(8 ln(n / p)); broadband noise has
    smaller peaks, so this is conservative.
    """
    return math.sqrt(8.0 * math.log(max(n_windows, 1) / false_alarm))


def _events(
    run: RunResult, height: FloatArray, options: DiagnosisOptions, warnings: list[str]
) -> tuple[list[Event], dict[str, float], dict[str, float], dict[str, float]]:
    tr = run.traces
    assert tr is not None
    i0, i1, i2, i3 = run.boundaries.indices
    events: list[Event] = []
    thresholds: dict[str, float] = {}
    floors: dict[str, float] = {}
    min_snr: dict[str, float] = {}
    for axis in _present(run):
        w = tr.weighted[axis][i1 : i2 + 1]
        peaks, where = half_cycle_peaks(w)
        # As vibration.peak_to_peak: the first and last half-cycles are cut by the window.
        peaks, where = peaks[1:-1], where[1:-1] + i1
        max_pp = run.vibration[axis].pp.max_pkpk
        if peaks.size < 2 or not math.isfinite(max_pp):
            warnings.append(
                f'events {axis}: fewer than two whole half-cycles between boundaries 1 and 2: no events'
            )
            continue
        thr = (
            options.event_threshold_abs
            if options.event_threshold_abs is not None
            else options.event_threshold * max_pp
        )
        thresholds[axis] = float(thr)
        pp = peaks[:-1] + peaks[1:]
        # The axis's noise floor: robust to the few large events the run may hold.
        sigma = 1.4826 * float(np.median(np.abs(w - np.median(w))))
        k_min = event_min_snr(pp.size, options.event_false_alarm)
        floors[axis] = sigma
        min_snr[axis] = k_min
        if not sigma > 0:
            warnings.append(f'events {axis}: the weighted signal is constant: no noise floor, no events')
            continue
        snr = pp / sigma
        for k in np.nonzero((pp >= thr) & (snr >= k_min))[0]:
            j = int(where[k + 1])
            events.append(Event(axis, float(tr.t[j]), float(height[j]), float(pp[k]), snr=float(snr[k])))
    events.sort(key=lambda e: e.t_s)
    return events, thresholds, floors, min_snr


def _jolts(run: RunResult, height: FloatArray, options: DiagnosisOptions, warnings: list[str]) -> list[Jolt]:
    tr = run.traces
    assert tr is not None
    fs = run.sample_rate
    i0, i1, i2, i3 = run.boundaries.indices
    if 3.0 * options.jolt_highpass > fs:
        warnings.append(
            f'jolts: sample rate {fs:g} Hz too low for the {options.jolt_highpass:g} Hz high-pass '
            f'(needs at least {3 * options.jolt_highpass:g} Hz): no jolts'
        )
        return []
    if i3 - i0 < 2 * fs:
        warnings.append('jolts: run shorter than 2 s: no jolts')
        return []
    sos = signal.butter(4, options.jolt_highpass, btype='high', fs=fs, output='sos')
    out: list[Jolt] = []
    for axis in _present(run):
        hp = signal.sosfiltfilt(sos, tr.raw[axis])
        mag = np.abs(hp[i0 : i3 + 1])
        sigma = 1.4826 * float(np.median(mag))
        if sigma <= 0:
            continue
        idx, _ = signal.find_peaks(
            mag, height=options.jolt_snr * sigma, distance=max(1, int(round(options.jolt_separation_s * fs)))
        )
        for k in idx:
            j = int(k + i0)
            out.append(Jolt(axis, float(tr.t[j]), float(height[j]), float(mag[k]), float(mag[k] / sigma)))
    out.sort(key=lambda e: e.t_s)
    return out


def diagnose_run(run: RunResult, options: DiagnosisOptions | None = None) -> RunDiagnostics:
    """Diagnose one analysed run (analysed with ``keep_traces=True``)."""
    options = options or DiagnosisOptions()
    tr = run.traces
    if tr is None or not tr.raw:
        msg = 'run has no traces; analyse with keep_traces=True'
        raise ValueError(msg)
    warnings: list[str] = []
    fs = run.sample_rate
    i0, i1, i2, i3 = run.boundaries.indices
    dist = distance(tr.vel, fs)
    height = dist - dist[i0]
    drift = float(integrate(tr.accel, fs)[-1])
    at_rest = not any('does not end at rest' in w for w in run.warnings)
    reliable = True
    if not at_rest:
        warnings.append(
            'heights: the run does not end at rest, velocity drift not removed: heights uncertain'
        )
        reliable = False
    elif not getattr(run, 'complete', True):
        warnings.append('heights: the run is incomplete (see its warnings): heights uncertain')
        reliable = False
    elif abs(drift) > DRIFT_WARN_FRACTION * run.motion.v_max:
        warnings.append(
            f'heights: velocity drift {drift:+.3f} m/s (more than {100 * DRIFT_WARN_FRACTION:g} % of '
            'the top speed) removed as a constant offset: heights uncertain'
        )
        reliable = False
    direction = int(run.motion.direction)
    speed = run.motion.v95 if math.isfinite(run.motion.v95) else run.motion.v_max
    spectrum, window, resolution = _spectrum(run, options, warnings)
    events, thresholds, floors, min_snr = _events(run, height, options, warnings)
    jolts = _jolts(run, height, options, warnings)
    modes: list[Mode] = []
    for axis in _present(run, HORIZONTAL) if options.modes else ():
        found, notes = estimate_modes(
            [(tr.raw[axis][i1 : i2 + 1], direction)], fs, axis=axis, speed=speed, options=options.modal
        )
        modes += found
        warnings += notes
    return RunDiagnostics(
        index=run.index,
        source=run.source,
        direction=direction,
        travel_m=float(height[i3]),
        speed_m_s=float(speed),
        end_stamp=run.end_stamp,
        spectrum=spectrum,
        spectrum_window_s=window,
        spectrum_resolution_hz=resolution,
        events=events,
        event_thresholds=thresholds,
        noise_floors=floors,
        event_min_snr=min_snr,
        jolts=jolts,
        modes=modes,
        warnings=warnings,
        velocity_drift_m_s=drift,
        heights_reliable=reliable,
        sample_rate=fs,
        t=tr.t[i0 : i3 + 1],
        height=height[i0 : i3 + 1],
        weighted={a: tr.weighted[a][i0 : i3 + 1] for a in AXES},
        constant_speed={a: tr.raw[a][i1 : i2 + 1] for a in _present(run, HORIZONTAL)},
    )
