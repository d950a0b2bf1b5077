"""Diagnosis of lift runs: what shakes, at which frequency, where in the hoistway, and why.

ROS-free; works on an analysed run (:class:`~hsehv_analysis.iso.analysis.RunResult` with traces, so
analyse with ``keep_traces=True``). Per run, :func:`diagnose_run` gives

``spectrum``
    Welch PSD of the unweighted x, y, z acceleration between boundaries 1 and 2 (Hann segments,
    50 % overlap) and its five strongest peaks. A peak's amplitude is that of the sine that carries
    the power of the peak's main lobe (the peak bin +- 2 bins): exact for a tone, the amplitude in a
    five-bin band for a resonance.
``events``
    Every peak-to-peak value (two consecutive half-cycles, as ISO 18738-1 counts them, found by
    :func:`hsehv_analysis.iso.vibration.half_cycle_peaks`) of the Wd/Wk-weighted signal between
    boundaries 1 and 2 at or above a threshold (default 50 % of the axis's max pk-pk), with its
    time, the car's position and the value. The time is that of the later half-cycle's peak, as
    for the run's max pk-pk.
``jolts``
    Short transients (a guide shoe crossing a rail step, a roller hitting a bracket): peaks of the
    unweighted acceleration, high-passed zero-phase above the car's modes (default 10 Hz), at or
    above ``jolt_snr`` robust standard deviations (1.4826 x median absolute value over boundaries
    0-3). Zero-phase filtering does not delay them, so they locate their cause to the sample.
``modes``
    Horizontal modes of the car from the ride alone: see :mod:`hsehv_analysis.diagnosis.modal`.

Heights are the car's position along the hoistway from the run's start floor (boundary 0), + up,
from the vertical velocity the analysis integrated (:mod:`hsehv_analysis.iso.kinematics`). Runs of
one lift (one file or several, up and down) are put into one hoistway frame by
:func:`diagnose_lift`, which marks what occurs at the same height in both directions as rail
induced and the rest as car/drive related.

Where a part cannot be estimated (region too short, sample rate too low, no rest at the end for
heights), it says so in ``warnings`` and gives no number.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import signal

from hsehv_analysis.diagnosis.modal import ModalOptions, Mode, estimate_modes
from hsehv_analysis.errors import ConfigError
from hsehv_analysis.iso.analysis import RunResult
from hsehv_analysis.iso.kinematics import distance, integrate
from hsehv_analysis.iso.vibration import half_cycle_peaks
from hsehv_analysis.recordings.files import FileResult
from hsehv_core import schema
from hsehv_core.jsonable import finite_or_none
from hsehv_core.units import MG

FloatArray = npt.NDArray[np.float64]

AXES = ('x', 'y', 'z')
HORIZONTAL = ('x', 'y')
CAUSES = ('rail', 'car/drive', 'unknown')
MIN_SPECTRUM_S = 2.0
"""Shortest constant-speed region that gets a spectrum [s]."""
DRIFT_WARN_FRACTION = 0.05
"""Velocity drift (end velocity before drift removal) above which heights are flagged, as a fraction
of the run's maximum speed [1]."""


@dataclass
class DiagnosisOptions:
    """What to diagnose and how (SI units)."""

    event_threshold: float = 0.5
    """Events: fraction of the axis's max pk-pk (0 < f <= 1)."""
    event_threshold_abs: float | None = None
    """Events: absolute threshold [m/s^2]; overrides ``event_threshold`` if set."""
    event_false_alarm: float = 0.01
    """Events: chance of one noise event on an axis over a whole run [1]: sets the signal-to-noise
    ratio an event needs above its axis's noise floor (see :func:`event_min_snr`)."""
    spectrum_band: tuple[float, float] = (0.3, 80.0)
    """Band of the spectral peaks [Hz]; the upper end is capped by the Nyquist frequency."""
    spectrum_segment_s: float = 8.0
    """Longest Welch segment [s]; shorter regions use half their length (three averages)."""
    n_peaks: int = 5
    """Spectral peaks reported per axis."""
    jolt_highpass: float = 10.0
    """Corner of the zero-phase 4th-order Butterworth high-pass of the jolt detector [Hz]."""
    jolt_snr: float = 5.0
    """Jolt threshold in robust standard deviations of the high-passed signal [1]."""
    jolt_separation_s: float = 0.2
    """Jolts closer than this are one jolt [s]."""
    match_tolerance: float = 0.5
    """Same height in both directions within this [m]."""
    start_heights: tuple[float, ...] | None = None
    """Hoistway height of each run's start floor [m], in run order; None: chained (see diagnose_lift)."""
    shoes: tuple[float, float] | None = None
    """Distances from the height reference up to the upper and down to the lower guide shoes [m]:
    rail jolts L = sum apart become joints."""
    modal: ModalOptions = field(default_factory=ModalOptions)
    modes: bool = True
    """Estimate modes (the slowest part: about a second per axis and run)."""

    def __post_init__(self) -> None:
        """Validate."""
        if not 0.0 < self.event_threshold <= 1.0:
            msg = f'event threshold must be a fraction in (0, 1], got {self.event_threshold}'
            raise ConfigError(msg)
        if not 0.0 < self.event_false_alarm < 1.0:
            msg = f'event false-alarm probability must be in (0, 1), got {self.event_false_alarm}'
            raise ConfigError(msg)
        if self.event_threshold_abs is not None and not self.event_threshold_abs > 0:
            msg = f'absolute event threshold must be > 0 m/s^2, got {self.event_threshold_abs}'
            raise ConfigError(msg)
        lo, hi = self.spectrum_band
        if not 0.0 < lo < hi:
            msg = f'spectrum band must be 0 < low < high, got {self.spectrum_band}'
            raise ConfigError(msg)
        if self.match_tolerance <= 0 or self.jolt_snr <= 0 or self.jolt_highpass <= 0:
            msg = 'match tolerance, jolt threshold and jolt high-pass must be > 0'
            raise ConfigError(msg)
        if self.shoes is not None and (len(self.shoes) != 2 or min(self.shoes) <= 0):
            msg = f'shoes must be two distances > 0 m (upper, lower), got {self.shoes}'
            raise ConfigError(msg)


def parse_floats(text: str | None, what: str, count: int | None = None) -> tuple[float, ...] | None:
    """Parse comma-separated numbers; None for None; ConfigError naming ``what`` otherwise."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(','))
    except ValueError:
        msg = f'{what} must be comma-separated numbers, got {text!r}'
        raise ConfigError(msg) from None
    if not all(math.isfinite(v) for v in values) or (count is not None and len(values) != count):
        msg = f'{what} must be {count or "some"} finite comma-separated numbers, got {text!r}'
        raise ConfigError(msg)
    return values


def add_diagnosis_arguments(p: argparse.ArgumentParser) -> None:
    """Add the diagnosis options to the command line of ``python -m hsehv_analysis``."""
    p.add_argument(
        '--diagnose',
        action='store_true',
        help='add diagnostics: spectral peaks, events, jolts and modes per run; rail or car/drive '
        'across the runs (docs/diagnosis.md)',
    )
    p.add_argument(
        '--event-threshold',
        default='0.5',
        metavar='T',
        help='diagnose: event threshold, a fraction of the max pk-pk (0.5), a percentage (50%%) or '
        'a level (12mg)',
    )
    p.add_argument(
        '--start-heights',
        metavar='H,...',
        help="diagnose: hoistway height [m] of each run's start floor, in run order; default: "
        'each run starts where the previous one ended',
    )
    p.add_argument(
        '--shoes',
        metavar='UPPER,LOWER',
        help='diagnose: distances [m] up to the upper and down to the lower guide shoes: rail '
        'jolts one shoe distance apart become joints',
    )


def diagnosis_options(args: argparse.Namespace) -> DiagnosisOptions:
    """Return the diagnosis options of a parsed command line (ConfigError on bad values)."""
    fraction, absolute = parse_threshold(args.event_threshold)
    return DiagnosisOptions(
        event_threshold=fraction,
        event_threshold_abs=absolute,
        start_heights=parse_floats(args.start_heights, 'start heights'),
        shoes=parse_floats(args.shoes, 'shoes', count=2),
    )  # type: ignore[arg-type]


def parse_threshold(text: str) -> tuple[float, float | None]:
    """Parse an event threshold: ``0.5`` (fraction of max pk-pk) or ``12mg`` (absolute).

    Returns (fraction, absolute [m/s^2] or None).
    """
    t = text.strip().lower()
    try:
        if t.endswith('mg'):
            return 0.5, float(t[:-2]) * MG
        if t.endswith('%'):
            return float(t[:-1]) / 100.0, None
        return float(t), None
    except ValueError:
        msg = f'event threshold must be a fraction (0.5), a percentage (50%) or a level (12mg), got {text!r}'
        raise ConfigError(msg) from None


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


@dataclass
class RailEvent:
    """Something found at the same hoistway height in both directions."""

    kind: str
    """'event' (weighted pk-pk) or 'jolt'."""
    axis: str
    height_m: float
    """Mean hoistway height of the matched items [m]."""
    spread_m: float
    """Largest distance of a matched item from the mean [m]."""
    n_up: int
    n_down: int
    peak: float
    """Largest pk-pk (events) or high-passed peak (jolts) among the matched items [m/s^2]."""
    runs: list[int]
    """Positions of the runs (in the list given to diagnose_lift) that saw it."""
    snr: float = math.inf
    """Confidence: the smallest signal-to-noise ratio among the matched items [1]."""
    n_runs_passing: int = 0
    """Runs whose travel passes its height; ``len(runs)`` of them agree."""

    @property
    def n_runs(self) -> int:
        """Runs that saw it."""
        return len(self.runs)


@dataclass
class Joint:
    """A rail joint: rail jolts one shoe distance apart (upper shoe first going up)."""

    axis: str
    height_m: float
    """Hoistway height of the joint on the rail [m]."""
    upper_shoe_at_m: float
    lower_shoe_at_m: float
    """Hoistway heights of the height reference when each shoe crossed it [m]."""


@dataclass
class LiftDiagnostics:
    """Diagnosis across the runs of one lift."""

    start_heights: list[float]
    rail_events: list[RailEvent]
    joints: list[Joint]
    warnings: list[str]
    alignment: str
    modes: list[Mode] = field(default_factory=list)
    """Modes fitted to the constant-speed regions of all runs together."""
    matching: list[dict[str, Any]] = field(default_factory=list)
    """Per kind and axis: items, items matched by height, matches expected by chance."""


def _group(
    items: list[tuple[float, int, int, float, float]], tol: float
) -> list[list[tuple[float, int, int, float, float]]]:
    """Group (height, run position, direction, peak, snr) items whose consecutive heights are within tol."""
    items = sorted(items)
    groups: list[list[tuple[float, int, int, float, float]]] = []
    for it in items:
        if groups and it[0] - groups[-1][-1][0] <= tol:
            groups[-1].append(it)
        else:
            groups.append([it])
    return groups


def diagnose_lift(runs: list[RunDiagnostics], options: DiagnosisOptions | None = None) -> LiftDiagnostics:
    """Put runs of one lift into one hoistway frame and classify events and jolts.

    Frame: with ``options.start_heights`` each run starts at the given height; otherwise run 0 starts
    at 0 and every further run where the previous one ended (consecutive runs of one recording, or
    files given in travel order). An event or jolt is rail induced (``cause = 'rail'``) when an item
    of the same kind and axis lies within ``match_tolerance`` of its hoistway height in a run of the
    other direction; car/drive related when runs of the other direction pass that height but show
    nothing there; unknown when no run of the other direction passes it. Sets ``cause`` and
    ``start_height_m`` on the runs.
    """
    options = options or DiagnosisOptions()
    warnings: list[str] = []
    tol = options.match_tolerance
    if options.start_heights is not None:
        if len(options.start_heights) != len(runs):
            msg = f'{len(options.start_heights)} start heights given for {len(runs)} runs'
            raise ConfigError(msg)
        starts = [float(h) for h in options.start_heights]
        alignment = 'start heights given'
    else:
        starts = []
        h = 0.0
        for r in runs:
            starts.append(h)
            h += r.travel_m
        alignment = 'chained: run 0 starts at 0 m, each further run where the previous one ended'
        if len(runs) > 1:
            warnings.append(
                'heights aligned assuming each run starts where the previous one ended '
                '(give the start heights otherwise)'
            )
    for r, s in zip(runs, starts):
        r.start_height_m = s
        for item in (*r.events, *r.jolts):
            item.cause = 'unknown'
    if any(not r.heights_reliable for r in runs):
        warnings.append('some runs have uncertain heights (see their warnings): matching by height may fail')
    modes = _lift_modes(runs, options, warnings)
    ups = [i for i, r in enumerate(runs) if r.direction > 0]
    downs = [i for i, r in enumerate(runs) if r.direction < 0]
    rail: list[RailEvent] = []
    matching: list[dict[str, Any]] = []
    if not ups or not downs:
        warnings.append('rail or car/drive: needs runs in both directions; causes left unknown')
        return LiftDiagnostics(starts, rail, [], warnings, alignment, modes, matching)
    spans = {i: sorted((starts[i], starts[i] + runs[i].travel_m)) for i in range(len(runs))}
    for a, b in ((ups, downs), (downs, ups)):
        for i in a:
            lo, hi = spans[i]
            if not any(min(hi, spans[j][1]) - max(lo, spans[j][0]) > 0.5 * (hi - lo) for j in b):
                warnings.append(
                    f'run {runs[i].index} of {runs[i].source}: runs of the other direction cover '
                    'less than half of its travel; check the start heights'
                )
    for kind in ('event', 'jolt'):
        for axis in AXES:
            items = []
            for pos, r in enumerate(runs):
                seq = r.events if kind == 'event' else r.jolts
                for it in seq:
                    if it.axis == axis:
                        items.append((starts[pos] + it.height_m, pos, r.direction, it))
            counts = {pos: sum(1 for _, p2, _, _ in items if p2 == pos) for pos in range(len(runs))}
            chance = 0.0
            for it_h, _, d, it in items:
                other = [(h2, p2) for h2, p2, d2, _ in items if d2 != d]
                passing = [j for j in (downs if d > 0 else ups) if spans[j][0] <= it_h <= spans[j][1]]
                # items of the other direction per metre near this height, if placed at random
                density = sum(counts[j] / max(spans[j][1] - spans[j][0], 1e-9) for j in passing)
                chance += min(1.0, 2.0 * tol * density)
                if any(abs(h2 - it_h) <= tol for h2, _ in other):
                    it.cause = 'rail'
                else:
                    it.cause = 'car/drive' if passing else 'unknown'
            n_rail = sum(1 for *_, it in items if it.cause == 'rail')
            if items:
                matching.append(
                    {
                        'kind': kind,
                        'axis': axis,
                        'items': len(items),
                        'rail': n_rail,
                        'expected_by_chance': round(chance, 1),
                    }
                )
                if n_rail and chance > 0.3 * n_rail:
                    warnings.append(
                        f'{kind}s {axis}: {n_rail} of {len(items)} matched by height, about '
                        f'{chance:.0f} would match by chance at this density: weak evidence'
                    )
            matched = [
                (h, pos, d, (it.pkpk if kind == 'event' else it.amplitude), it.snr)
                for h, pos, d, it in items
                if it.cause == 'rail'
            ]
            for g in _group(matched, tol):
                hs = np.array([x[0] for x in g])
                n_up = sum(1 for x in g if x[2] > 0)
                n_down = len(g) - n_up
                if not n_up or not n_down:
                    continue
                mean = float(hs.mean())
                passing_all = sum(1 for lo, hi in spans.values() if lo - tol <= mean <= hi + tol)
                rail.append(
                    RailEvent(
                        kind,
                        axis,
                        mean,
                        float(np.max(np.abs(hs - mean))),
                        n_up,
                        n_down,
                        float(max(x[3] for x in g)),
                        sorted({x[1] for x in g}),
                        float(min(x[4] for x in g)),
                        passing_all,
                    )
                )
    # Ranked by severity within each kind (pk-pk events first, then jolts).
    rail.sort(key=lambda e: (e.kind, -e.peak))
    joints: list[Joint] = []
    if options.shoes is not None:
        l1, l2 = options.shoes
        span = l1 + l2
        jolt_rail = sorted((e for e in rail if e.kind == 'jolt'), key=lambda e: e.height_m)
        used: set[int] = set()
        for i, up_e in enumerate(jolt_rail):
            for k, low_e in enumerate(jolt_rail):
                if k in used or i in used or low_e.axis != up_e.axis:
                    continue
                if abs(low_e.height_m - up_e.height_m - span) <= tol:
                    h = 0.5 * ((up_e.height_m + l1) + (low_e.height_m - l2))
                    joints.append(Joint(up_e.axis, h, up_e.height_m, low_e.height_m))
                    used.update((i, k))
        joints.sort(key=lambda j: j.height_m)
    return LiftDiagnostics(starts, rail, joints, warnings, alignment, modes, matching)


def _lift_modes(runs: list[RunDiagnostics], options: DiagnosisOptions, warnings: list[str]) -> list[Mode]:
    """Modes from all runs at one sample rate and one speed (within 5 %), fitted together."""
    usable = [r for r in runs if r.constant_speed and r.sample_rate > 0 and math.isfinite(r.speed_m_s)]
    if len(usable) < 2 or not options.modes:
        return []
    ref = max(usable, key=lambda r: max(v.size for v in r.constant_speed.values()))
    group = [
        r
        for r in usable
        if r.sample_rate == ref.sample_rate and abs(r.speed_m_s - ref.speed_m_s) <= 0.05 * ref.speed_m_s
    ]
    if len(group) < len(usable):
        warnings.append(
            f'modes of the lift: {len(usable) - len(group)} runs at another speed or sample rate left out'
        )
    if len(group) < 2:
        return []
    speed = float(np.mean([r.speed_m_s for r in group]))
    out: list[Mode] = []
    for axis in HORIZONTAL:
        if not all(axis in r.constant_speed for r in group):
            continue
        found, notes = estimate_modes(
            [(r.constant_speed[axis], r.direction) for r in group],
            ref.sample_rate,
            axis=axis,
            speed=speed,
            options=options.modal,
        )
        out += found
        warnings += [f'{n} (lift, {len(group)} runs)' for n in notes]
    return out


def diagnosis_text(runs: list[RunDiagnostics], lift: LiftDiagnostics) -> str:
    """Return a readable summary of the diagnosis of runs and of the lift."""
    out = []
    for d in runs:
        out.append(
            f'== diagnosis: {d.source}  run {d.index}  ({"up" if d.direction > 0 else "down"}, '
            f'{abs(d.travel_m):.2f} m at {d.speed_m_s:.2f} m/s, from {d.start_height_m:.2f} m in the '
            "hoistway; heights below from the run's start)"
        )
        for axis, sp in d.spectrum.items():
            peaks = ', '.join(f'{p.f_hz:.2f} Hz {p.amplitude / MG:.2f} mg' for p in sp.peaks) or 'none'
            out.append(f'  {axis} spectral peaks: {peaks}')
        for m in d.modes:
            out.append(
                f'  {m.axis} mode: {m.f_hz:.3f} +- {m.f_std_hz:.3f} Hz, zeta {m.zeta:.3f} +- {m.zeta_std:.3f}'
            )
        thr = ', '.join(
            f'{a} {v / MG:.2f} mg and snr {d.event_min_snr.get(a, math.nan):.1f} over a noise floor of '
            f'{d.noise_floors.get(a, math.nan) / MG:.3f} mg'
            for a, v in d.event_thresholds.items()
        )
        out.append(f'  events ({len(d.events)}; thresholds {thr}):')
        for e in sorted(d.events, key=lambda e: -e.pkpk)[:10]:
            out.append(
                f'    {e.axis} t {e.t_s:8.3f} s  height {e.height_m:8.2f} m  pk-pk {e.pkpk / MG:7.2f} mg '
                f'(snr {e.snr:.1f})  {e.cause}'
            )
        if len(d.events) > 10:
            out.append(f'    ... {len(d.events) - 10} more (largest shown; all in --json)')
        out.append(f'  jolts ({len(d.jolts)}):')
        for j in d.jolts:
            out.append(
                f'    {j.axis} t {j.t_s:8.3f} s  height {j.height_m:8.2f} m  {j.amplitude / MG:7.2f} mg '
                f'({j.snr:.1f} sigma)  {j.cause}'
            )
        out += [f'  warning: {w}' for w in d.warnings]
    if len(runs) > 1:
        out.append(f'== diagnosis across {len(runs)} runs ({lift.alignment})')
        for e in lift.rail_events:
            out.append(
                f'  rail {e.kind:5s} {e.axis} at {e.height_m:8.2f} m (+- {e.spread_m:.2f} m, {e.n_up} up, '
                f'{e.n_down} down, {e.n_runs} of {e.n_runs_passing} runs, peak {e.peak / MG:.2f} mg, '
                f'snr {e.snr:.1f})'
            )
        for j in lift.joints:
            out.append(
                f'  joint on the rail at {j.height_m:8.2f} m ({j.axis}; shoes crossed it with the car at '
                f'{j.upper_shoe_at_m:.2f} and {j.lower_shoe_at_m:.2f} m)'
            )
        for m in lift.modes:
            out.append(
                f'  {m.axis} mode (all runs): {m.f_hz:.3f} +- {m.f_std_hz:.3f} Hz, zeta {m.zeta:.3f} '
                f'+- {m.zeta_std:.3f}'
            )
        out += [f'  warning: {w}' for w in lift.warnings]
    return '\n'.join(out)


def diagnose_file(
    result: FileResult, options: DiagnosisOptions, plot_dir: str | Path | None = None
) -> list[list[RunDiagnostics]]:
    """Diagnose every run of an analysed input (runs with traces), write their figures into plot_dir,
    drop the traces. Returns the diagnoses per stream, in the order of ``result.streams``."""
    out = []
    path = Path(result.source)
    for stream in result.streams:
        stem = path.stem or path.name or 'run'
        if len(result.streams) > 1:
            stem += '_' + stream.topic.strip('/').replace('/', '_')
        found = []
        for run in stream.runs:
            d = diagnose_run(run, options)
            if plot_dir is not None:
                from hsehv_analysis.diagnosis.diagplot import plot_run_diagnostics  # noqa: PLC0415

                plot_run_diagnostics(d, plot_dir, stem=stem)
            run.traces = None
            found.append(d)
        out.append(found)
    return out


def finish_diagnosis(
    files: list[tuple[dict[str, Any], list[list[RunDiagnostics]]]],
    options: DiagnosisOptions,
    plot_dir: str | Path | None = None,
    *,
    text: bool = False,
) -> dict[str, Any]:
    """Diagnose across all runs of the inputs, add each run's ``diagnostics`` to its JSON dict (the
    ``to_dict`` of its file), write the lift figure, print the text summary if ``text``; return the
    JSON-ready diagnosis across runs."""
    runs = [d for _, streams in files for found in streams for d in found]
    lift = diagnose_lift(runs, options)
    for doc, streams in files:
        for sdoc, found in zip(doc['streams'], streams):
            for rdoc, d in zip(sdoc['runs'], found):
                rdoc['diagnostics'] = run_diagnostics_to_dict(d)
    if plot_dir is not None and len(runs) > 1:
        from hsehv_analysis.diagnosis.diagplot import plot_lift  # noqa: PLC0415

        plot_lift(runs, lift, plot_dir)
    if text:
        print(diagnosis_text(runs, lift), flush=True)
    return lift_diagnostics_to_dict(lift)


def _num(value: float | None, scale: float = 1.0, digits: int = 6) -> float | None:
    return finite_or_none(value, scale, digits)


def run_diagnostics_to_dict(d: RunDiagnostics) -> dict[str, Any]:
    """Return a JSON-ready dict of one run's diagnosis (SI units, vibration also in mg)."""
    spectrum: dict[str, Any] = {
        'window_s': list(d.spectrum_window_s) if d.spectrum_window_s else None,
        'resolution_hz': _num(d.spectrum_resolution_hz),
        'method': 'Welch, Hann, 50 % overlap, unweighted acceleration between boundaries 1 and 2; '
        'amplitude of the sine carrying the peak bin +- 2 bins',
    }
    for axis, s in d.spectrum.items():
        spectrum[axis] = {
            'band_hz': [_num(s.band[0]), _num(s.band[1])],
            'peaks': [
                {
                    'f_hz': _num(p.f_hz, digits=4),
                    'amplitude_mg': _num(p.amplitude, MG, 3),
                    'amplitude_m_s2': _num(p.amplitude),
                }
                for p in s.peaks
            ],
        }
    return {
        'direction': 'up' if d.direction > 0 else 'down',
        'travel_m': _num(d.travel_m, digits=3),
        'speed_m_s': _num(d.speed_m_s, digits=4),
        'start_height_m': _num(d.start_height_m, digits=3),
        'velocity_drift_m_s': _num(d.velocity_drift_m_s, digits=4),
        'heights_reliable': d.heights_reliable,
        'spectrum': spectrum,
        'event_thresholds_mg': {a: _num(v, MG, 3) for a, v in d.event_thresholds.items()},
        'noise_floor_mg': {a: _num(v, MG, 4) for a, v in d.noise_floors.items()},
        'event_min_snr': {a: _num(v, digits=2) for a, v in d.event_min_snr.items()},
        'events': [
            {
                'axis': e.axis,
                't_s': _num(e.t_s, digits=4),
                'height_m': _num(e.height_m, digits=3),
                'pkpk_mg': _num(e.pkpk, MG, 3),
                'snr': _num(e.snr, digits=2),
                'cause': e.cause,
            }
            for e in d.events
        ],
        'jolts': [
            {
                'axis': j.axis,
                't_s': _num(j.t_s, digits=4),
                'height_m': _num(j.height_m, digits=3),
                'amplitude_mg': _num(j.amplitude, MG, 3),
                'snr': _num(j.snr, digits=2),
                'cause': j.cause,
            }
            for j in d.jolts
        ],
        'modes': [m.to_dict() for m in d.modes],
        'warnings': list(d.warnings),
    }


def lift_diagnostics_to_dict(lift: LiftDiagnostics) -> dict[str, Any]:
    """Return a JSON-ready dict of the diagnosis across runs."""
    return {
        'schema': schema.DIAGNOSIS,
        'alignment': lift.alignment,
        'start_heights_m': [_num(h, digits=3) for h in lift.start_heights],
        'rail_events': [
            {
                'kind': e.kind,
                'axis': e.axis,
                'height_m': _num(e.height_m, digits=3),
                'spread_m': _num(e.spread_m, digits=3),
                'n_up': e.n_up,
                'n_down': e.n_down,
                'peak_mg': _num(e.peak, MG, 3),
                'snr': _num(e.snr, digits=2),
                'runs': e.runs,
                'n_runs': e.n_runs,
                'n_runs_passing': e.n_runs_passing,
            }
            for e in lift.rail_events
        ],
        'joints': [
            {
                'axis': j.axis,
                'height_m': _num(j.height_m, digits=3),
                'upper_shoe_at_m': _num(j.upper_shoe_at_m, digits=3),
                'lower_shoe_at_m': _num(j.lower_shoe_at_m, digits=3),
            }
            for j in lift.joints
        ],
        'modes': [m.to_dict() for m in lift.modes],
        'matching': list(lift.matching),
        'warnings': list(lift.warnings),
    }


__all__ = [
    'AxisSpectrum',
    'DiagnosisOptions',
    'Event',
    'Joint',
    'Jolt',
    'LiftDiagnostics',
    'Mode',
    'RailEvent',
    'RunDiagnostics',
    'SpectrumPeak',
    'add_diagnosis_arguments',
    'diagnose_file',
    'diagnose_lift',
    'diagnose_run',
    'diagnosis_options',
    'diagnosis_text',
    'event_min_snr',
    'finish_diagnosis',
    'lift_diagnostics_to_dict',
    'parse_floats',
    'parse_threshold',
    'run_diagnostics_to_dict',
]
