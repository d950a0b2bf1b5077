"""Analyse recordings: runs, boundaries, vibration, motion and sound metrics, warnings."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hsehv_analysis.errors import ConfigError, NoRunError, RecordingError
from hsehv_analysis.iso.boundaries import (
    Boundaries,
    BoundaryOptions,
    RunShape,
    Sensitivity,
    boundary_sensitivity,
    place_boundaries,
)
from hsehv_analysis.iso.clock import StreamClock
from hsehv_analysis.iso.kinematics import distance, velocity
from hsehv_analysis.iso.limits import Verdict, evaluate, get_preset
from hsehv_analysis.iso.motion import MotionMetrics, lsq_slope, motion_metrics
from hsehv_analysis.iso.runs import RunSegmenter, Segment, SegmenterOptions
from hsehv_analysis.iso.sound import SoundLevels, sound_levels
from hsehv_analysis.iso.vibration import HalfCycles, PeakToPeak
from hsehv_analysis.iso.weighting import (
    AXIS_WEIGHTING,
    MOTION_CUTOFF_HZ,
    MOTION_FILTER,
    Biquads,
    apply_exact,
    motion_lowpass,
)
from hsehv_analysis.recordings.recording import Recording

FloatArray = npt.NDArray[np.float64]

MIN_RATE_HZ = 256.0
MIN_N = 20
CLIP_RUN = 4
CLIP_PLATEAU_S = 0.2
MAX_RESAMPLE_GROWTH = 4.0
"""Resampling irregular stamps may not need more than this many times the samples read."""

MAX_GAP_S = 0.005
"""Loss tolerance, longest gap [s]. A run's samples are counted against its first and last stamp
and its nominal rate. A single missing sample (one step of two periods) is interpolated at any rate;
a gap of more consecutive missing samples is tolerated only while it lasts at most MAX_GAP_S (5
samples at 1 kHz, one at 256 Hz). Any longer gap makes the run incomplete: its numbers are still
given, for diagnosis, but ``complete`` is false and a warning names the gaps."""

MAX_MISSING_FRACTION = 0.001
"""Loss tolerance, total: a run missing more than this fraction of its expected samples (0.1 %), in
gaps of any length, is incomplete [1]."""


@dataclass
class AnalysisOptions:
    """How to analyse a recording."""

    boundaries: BoundaryOptions = field(default_factory=BoundaryOptions)
    segmenter: SegmenterOptions = field(default_factory=SegmenterOptions)
    gravity: str | float = 'auto'
    """'auto': subtract the rest level measured before each run (gravity and offsets);
    'none': use the data as it is; a number: subtract it from z [m/s^2]."""
    limits: str | None = None
    """Limit preset name or YAML path; None: no verdicts."""
    hysteresis: float = 0.0
    """Zero-crossing hysteresis [m/s^2] (assumed option; 0 = off)."""
    weighting_method: str = 'exact'
    """'exact' (frequency domain) or 'digital' (causal biquads, as live)."""
    keep_traces: bool = False

    def __post_init__(self) -> None:
        """Validate."""
        if self.weighting_method not in ('exact', 'digital'):
            msg = f'weighting method must be exact or digital, got {self.weighting_method!r}'
            raise ConfigError(msg)
        if isinstance(self.gravity, str) and self.gravity not in ('auto', 'none'):
            try:
                self.gravity = float(self.gravity)
            except ValueError:
                msg = f'gravity must be auto, none or a number, got {self.gravity!r}'
                raise ConfigError(msg) from None
        if self.limits:
            get_preset(self.limits)


@dataclass
class AxisResult:
    """Vibration result of one axis."""

    axis: str
    weighting: str
    pp: PeakToPeak
    present: bool = True
    """False when the source has no data on this axis (not in the file, or 0 in every sample)."""
    max_time_from_first_sample: float = math.nan
    """Time of the maximum peak-to-peak value from the source's first sample [s]."""


@dataclass
class Traces:
    """Time series of a run for plots (times from the source's first sample)."""

    t: FloatArray
    weighted: dict[str, FloatArray]
    accel: FloatArray
    vel: FloatArray
    jerk: FloatArray
    sound: FloatArray | None
    raw: dict[str, FloatArray] = field(default_factory=dict)
    """Unweighted x, y, z acceleration after the rest level was removed [m/s^2] (diagnosis)."""


@dataclass
class RunResult:
    """Result of one run."""

    index: int
    source: str
    sample_rate: float
    boundaries: Boundaries
    vibration: dict[str, AxisResult]
    motion: MotionMetrics
    sound: SoundLevels | None
    warnings: list[str]
    limit_preset: str
    verdicts: list[Verdict]
    end_stamp: float
    """Time of boundary 3 in the source clock [s]."""
    motion_filter: str = MOTION_FILTER
    weighting_method: str = 'exact'
    traces: Traces | None = None
    topic: str = ''
    """Acceleration topic analysed (bags); empty for files without topics."""
    frame: str = ''
    """frame_id of the topic's messages; empty when unknown."""
    origin: float = 0.0
    """Time of the source's first sample in the source clock [s]."""
    complete: bool = True
    """False when the result must not be trusted: samples missing beyond the tolerance (MAX_GAP_S,
    MAX_MISSING_FRACTION), the run cut by a time jump, a silence or the end of the data, not preceded
    by rest, or started during travel (warnings say why)."""
    samples_expected: int = 0
    """Samples the run should hold, from its first and last stamp and the nominal rate [1]."""
    samples_missing: int = 0
    """Samples missing by stamps and rate (isolated ones are interpolated) [1]."""
    samples_dropped: int = 0
    """Samples received but dropped while the run was read: duplicated stamps, and (from the reader
    or the live stream) malformed, out of order or far from the stream's clock [1]."""
    sensitivity: Sensitivity | None = None
    """How much the vibration statistics move across the admissible boundary rules."""

    def flat_metrics(self) -> dict[str, float]:
        """Return the metrics limits refer to, SI units."""
        out: dict[str, float] = {}
        for axis, res in self.vibration.items():
            out[f'{axis}.max_peak_to_peak'] = res.pp.max_pkpk
            out[f'{axis}.a95_peak_to_peak'] = res.pp.a95
        m = self.motion
        out.update(a_max=m.a_max, d_max=m.d_max, jerk_max=m.jerk_max, v_max=m.v_max)
        if self.sound is not None:
            out.update(lpa_max=self.sound.lpa_max, lpa_eq=self.sound.lpa_eq)
        return out


@dataclass(frozen=True)
class Losses:
    """Samples of a run counted against its stamps and nominal rate."""

    expected: int
    """Samples between the first and the last stamp at the nominal rate, both included [1]."""
    missing: int
    """Expected samples not received [1]."""
    gaps: int
    """Gaps beyond the tolerance of MAX_GAP_S [1]."""
    longest_gap_s: float
    """Longest time without a sample, beyond one period [s]."""

    @property
    def tolerated(self) -> bool:
        """True when the losses are within the stated tolerance (MAX_GAP_S, MAX_MISSING_FRACTION)."""
        return self.gaps == 0 and self.missing <= MAX_MISSING_FRACTION * self.expected

    def describe(self) -> str:
        """One line for the warnings."""
        text = f'{self.missing} of {self.expected} samples missing by their stamps'
        if self.gaps:
            text += (
                f', {self.gaps} gaps longer than {MAX_GAP_S * 1e3:g} ms '
                f'(longest {self.longest_gap_s * 1e3:.1f} ms)'
            )
        if not self.tolerated:
            text += ': beyond the tolerance, run incomplete'
        return text


def _distinct(times: npt.ArrayLike) -> FloatArray:
    """The distinct values of ``times``, sorted (as np.unique; without sorting times that increase)."""
    t = np.asarray(times, dtype=np.float64)
    if t.size > 1 and bool(np.all(t[1:] > t[:-1])):
        return t
    return np.unique(t)


def count_losses(times: npt.ArrayLike, fs: float) -> Losses:
    """Count the samples missing from ``times`` [s] at nominal rate ``fs`` [Hz] (see MAX_GAP_S)."""
    t = _distinct(times)
    t = t[np.isfinite(t)]
    if t.size == 0 or not fs > 0:
        return Losses(0, 0, 0, 0.0)
    expected = round((t[-1] - t[0]) * fs) + 1
    missing = max(0, expected - t.size)
    per_step = np.maximum(np.rint(np.diff(t) * fs) - 1, 0)
    longest = float(per_step.max()) / fs if per_step.size else 0.0
    gaps = int(np.count_nonzero((per_step >= 2) & (per_step / fs > MAX_GAP_S + 1e-9)))
    return Losses(expected, missing, gaps, longest)


LATERAL_FLOOR = 0.003
"""Weighted horizontal (x, y) RMS before a run below which the car counts as quiet at rest [m/s^2]."""

LATERAL_RATIO = 0.5
"""A run is suspect when its quietest second at speed vibrates horizontally less than this fraction
of the second before it started: the guide rails shake a moving car, so the "rest" before it was
travel and the "travel" rest (an analyser started during constant speed) [1]."""


def started_during_travel(
    lateral: FloatArray,
    accel: FloatArray,
    vel: FloatArray,
    fs: float,
    start: int,
) -> str:
    """Say why the rest before a run looks like travel, or return ''.

    ``lateral``: weighted horizontal acceleration magnitude [m/s^2]; ``accel``, ``vel``: vertical
    [m/s^2], [m/s]; ``start``: the sample that started the run (after the rest before it). An
    accelerometer cannot tell rest from constant speed in z, but rails excite the horizontal axes
    only while the car moves.
    """
    n = max(1, round(fs))
    pre = lateral[max(0, start - n) : max(0, start - n // 4)]
    if pre.size < n // 4:
        return ''
    pre_rms = float(np.sqrt(np.mean(pre * pre)))
    if pre_rms < LATERAL_FLOOR:
        return ''
    peak = float(np.max(np.abs(vel))) if vel.size else 0.0
    at_speed = (np.abs(vel) > 0.2 * peak) & (np.abs(accel) < 0.05)
    sq = np.where(at_speed, lateral * lateral, 0.0)
    csum = np.concatenate([[0.0], np.cumsum(sq)])
    cnt = np.concatenate([[0], np.cumsum(at_speed)])
    full = (cnt[n:] - cnt[:-n]) == n
    if not full.any():
        return ''
    quietest = float(np.sqrt(np.min((csum[n:] - csum[:-n])[full]) / n))
    if quietest >= LATERAL_RATIO * pre_rms:
        return ''
    return (
        f'horizontal vibration at speed ({quietest:.4f} m/s^2 RMS in its quietest second) below that '
        f'before the run ({pre_rms:.4f} m/s^2): the run probably started during travel; run incomplete'
    )


def _fix_nonfinite(data: FloatArray, name: str, warnings: list[str]) -> FloatArray:
    bad = ~np.isfinite(data)
    count = int(bad.sum())
    if not count:
        return data
    if count == data.size:
        msg = f'axis {name} holds no finite sample'
        raise RecordingError(msg)
    warnings.append(f'{count} non-finite samples on {name} replaced by interpolation')
    idx = np.arange(data.size)
    out = data.copy()
    out[bad] = np.interp(idx[bad], idx[~bad], data[~bad])
    return out


def _clipping(data: FloatArray, name: str, fs: float, warnings: list[str]) -> None:
    """Flag runs of identical samples at the extremes: a clipped vibration signal sits there for a
    few ms per cycle. Runs longer than CLIP_PLATEAU_S are a plateau of the motion (the constant
    acceleration of a noise-free simulated trip), not clipping."""
    for level in (data.max(), data.min()):
        if level == 0:
            continue
        same = data == level
        if np.count_nonzero(same) < CLIP_RUN:  # too few samples at the level for a run of CLIP_RUN
            continue
        at = np.concatenate([[False], same, [False]])
        edges = np.flatnonzero(at[1:] != at[:-1])
        runs = edges[1::2] - edges[::2]
        runs = runs[runs < CLIP_PLATEAU_S * fs]
        longest = int(np.max(runs)) if runs.size else 0
        if longest >= CLIP_RUN:
            warnings.append(
                f'possible clipping on {name}: {longest} consecutive samples at {level:.4g} m/s^2'
            )
            return


def prepare(rec: Recording, warnings: list[str]) -> Recording:
    """Return the recording sorted, finite and uniformly sampled; note what was changed."""
    if len(rec) < 8:
        msg = f'{rec.source or "recording"}: only {len(rec)} samples'
        raise RecordingError(msg)
    t = rec.times
    cols = {'x': rec.x, 'y': rec.y, 'z': rec.z}
    if rec.sound is not None:
        cols['sound'] = rec.sound
    if not np.all(np.isfinite(t)):
        msg = 'non-finite timestamps'
        raise RecordingError(msg)
    dt = np.diff(t)
    if np.any(dt <= 0):
        backwards = int(np.sum(dt < 0))
        order = np.argsort(t, kind='stable')
        t = t[order]
        keep = np.concatenate([[True], np.diff(t) > 0])
        dropped = int((~keep).sum())
        if backwards:
            warnings.append(f'{backwards} timestamps go back in time: samples sorted by time')
        if dropped:
            warnings.append(f'{dropped} duplicated timestamps: the later sample of each dropped')
        t = t[keep]
        cols = {k: v[order][keep] for k, v in cols.items()}
        dt = np.diff(t)
    for k in ('x', 'y', 'z'):
        if k not in rec.absent:
            cols[k] = _fix_nonfinite(cols[k], k, warnings)
    med = float(np.median(dt))
    fs = 1.0 / med
    if rec.sample_rate > 0 and abs(rec.sample_rate - fs) < 0.01 * fs:
        fs = rec.sample_rate
    if np.max(np.abs(dt - med)) > 0.05 * med:
        n = int(math.floor((t[-1] - t[0]) * fs + 1e-6)) + 1
        if n > MAX_RESAMPLE_GROWTH * t.size + 1000:
            msg = (
                f'{rec.source or "recording"}: {t.size} samples span {t[-1] - t[0]:.6g} s at a median '
                f'step of {med * 1e3:.4g} ms; resampling them would need {n} samples: check the time '
                'column and its unit (--time-unit)'
            )
            raise RecordingError(msg)
        grid = t[0] + np.arange(n) / fs
        gaps = int(np.sum(dt > 1.5 / fs))
        warnings.append(
            f'irregular timestamps (steps {dt.min() * 1e3:.2f} to {dt.max() * 1e3:.2f} ms, median '
            f'{med * 1e3:.2f} ms, {gaps} gaps over 1.5 periods): resampled to {fs:.6g} Hz',
        )
        cols = {k: np.interp(grid, t, v) for k, v in cols.items()}
        t = grid
    if fs <= 2.0 * MOTION_CUTOFF_HZ:
        msg = (
            f'{rec.source or "recording"}: sample rate {fs:.4g} Hz; the {MOTION_CUTOFF_HZ:g} Hz motion '
            f'filter of ISO 18738-1 needs more than {2 * MOTION_CUTOFF_HZ:g} Hz: nothing analysed'
        )
        raise RecordingError(msg)
    if fs < MIN_RATE_HZ - 1e-6:
        warnings.append(
            f'sample rate {fs:.4g} Hz below {MIN_RATE_HZ:.0f} Hz: weighting not ISO 8041 compliant'
        )
    for k in ('x', 'y', 'z'):
        if k not in rec.absent:
            _clipping(cols[k], k, fs, warnings)
    return Recording(
        times=t,
        x=cols['x'],
        y=cols['y'],
        z=cols['z'],
        sound=cols.get('sound'),
        source=rec.source,
        sample_rate=fs,
        origin=rec.origin,
        absent=rec.absent,
    )


def analyse_segment(seg: Segment, options: AnalysisOptions | None = None) -> RunResult:
    """Analyse one run segment (a run with rest before and after it)."""
    options = options or AnalysisOptions()
    warnings = list(seg.recording.warnings) + list(seg.notes)
    losses = count_losses(seg.recording.times, seg.recording.sample_rate)
    if losses.missing or losses.gaps:
        warnings.append(losses.describe())
    duplicated = len(seg.recording) - int(_distinct(seg.recording.times).size)
    rec = prepare(seg.recording, warnings)
    fs = rec.sample_rate
    bx, by, bz = seg.baseline
    x, y, z = rec.x, rec.y, rec.z
    if options.gravity == 'auto':
        x, y, z = x - bx, y - by, z - bz
    elif isinstance(options.gravity, float):
        z = z - options.gravity
        if abs(bz - options.gravity) > 0.2:
            warnings.append(
                f'z rests at {bz:.3f} m/s^2, {bz - options.gravity:+.3f} from --gravity '
                f'{options.gravity:g}: A and D are offset by it (--gravity auto measures the '
                'rest level)'
            )
    elif abs(bz) > 2.0:
        warnings.append(
            f'z rests at {bz:.3f} m/s^2 but --gravity none: the data seem to include gravity; '
            'A and D include it (use --gravity auto)'
        )
    assert rec.origin is not None
    t_rel = rec.times - rec.origin
    accel = motion_lowpass(z, fs)
    vel = velocity(accel, fs, at_rest_end=seg.ended_at_rest)
    dist = distance(vel, fs)
    shape = RunShape(accel, vel, fs) if options.boundaries.mode != 'manual' else None
    bnd = place_boundaries(t_rel, accel, vel, dist, fs, options.boundaries, shape=shape)
    warnings += bnd.warnings
    i0, i1, i2, i3 = bnd.indices
    vib: dict[str, AxisResult] = {}
    weighted: dict[str, FloatArray] = {}
    cycles: dict[str, HalfCycles] = {}
    for axis, data in (('x', x), ('y', y), ('z', z)):
        name = AXIS_WEIGHTING[axis]
        if axis in rec.absent or not np.any(rec_axis(rec, axis)):
            why = 'not in the source' if axis in rec.absent else '0 in every sample'
            warnings.append(f'{axis} absent ({why}): not reported')
            weighted[axis] = np.full(data.size, np.nan)
            vib[axis] = AxisResult(axis, name, PeakToPeak(math.nan, math.nan, 0, math.nan), present=False)
            continue
        if options.weighting_method == 'exact':
            w = apply_exact(data, fs, name)
        else:
            w = Biquads.weighting(name, fs)(data - data[: max(1, round(fs))].mean())
        weighted[axis] = w
        cycles[axis] = HalfCycles(w, hysteresis=options.hysteresis)
        pp = cycles[axis].window(i1, i2, fs)
        first = math.nan
        if math.isfinite(pp.max_time):
            first = float(t_rel[i1]) + pp.max_time
            pp.max_time += float(t_rel[i1] - t_rel[i0])
        if pp.n < MIN_N:
            warnings.append(f'{axis}: only N = {pp.n} peak-to-peak values (< {MIN_N})')
        vib[axis] = AxisResult(axis, name, pp, max_time_from_first_sample=first)
    if options.weighting_method == 'digital' and fs < 512:
        warnings.append('live digital weighting below 512 Hz: not ISO 8041 compliant above about 40 Hz')
    jerk = lsq_slope(accel, fs)
    motion = motion_metrics(accel, vel, dist, fs, bnd.indices, jerk)
    for phase in motion.absent:
        warnings.append(f'{phase} phase absent or cut by the recording: not reported')
    if not seg.ended_at_rest:
        warnings.append('run does not end at rest: velocity drift not removed')
    sens = boundary_sensitivity(
        t_rel,
        accel,
        vel,
        dist,
        fs,
        weighted,
        {a: v.pp for a, v in vib.items()},
        hysteresis=options.hysteresis,
        cycles=cycles,
        shape=shape,
    )
    warnings += sens.warnings
    lateral = np.hypot(np.nan_to_num(weighted['x']), np.nan_to_num(weighted['y']))
    travel = started_during_travel(lateral, accel, vel, fs, seg.pre_roll)
    if travel:
        warnings.append(travel)
    complete = seg.complete and losses.tolerated and not travel
    sound = None
    if rec.sound is not None and np.isfinite(rec.sound).any():
        if np.all(rec.sound[np.isfinite(rec.sound)] == 0.0):
            # EVIMP1 holds a noise column whether or not a sound level was recorded; a level of
            # exactly 0 dB(A) throughout is the writer's filler, not a measurement
            warnings.append('sound channel is 0 dB(A) throughout: no sound level recorded')
        else:
            sound = sound_levels(rec.sound[i1 : i2 + 1])
    result = RunResult(
        index=seg.index,
        source=rec.source,
        sample_rate=fs,
        boundaries=bnd,
        vibration=vib,
        motion=motion,
        sound=sound,
        warnings=warnings,
        limit_preset='',
        verdicts=[],
        end_stamp=float(rec.times[i3]),
        weighting_method=options.weighting_method,
        origin=float(rec.origin or 0.0),
        complete=complete,
        samples_expected=losses.expected,
        samples_missing=losses.missing,
        samples_dropped=duplicated,
        sensitivity=sens,
    )
    if options.limits:
        preset = get_preset(options.limits)
        result.limit_preset = preset.name
        result.verdicts = evaluate(preset, result.flat_metrics())
        if not preset.verified:
            warnings.append(f'limit preset {preset.name} is unverified')
        skipped = {lim.metric for lim in preset.limits} - {v.metric for v in result.verdicts}
        if skipped:
            warnings.append(f'limits not evaluated (metric not available): {", ".join(sorted(skipped))}')
    if options.keep_traces:
        result.traces = Traces(t_rel, weighted, accel, vel, jerk, rec.sound, raw={'x': x, 'y': y, 'z': z})
    return result


def iter_runs(
    chunks: Iterable[Recording],
    options: AnalysisOptions | None = None,
    *,
    sample_rate: float = 0.0,
    dropped: Callable[[], int] | None = None,
    topic: str = '',
) -> Iterator[RunResult]:
    """Analyse a stream of recording chunks run by run (memory: the current run).

    The samples go through a :class:`~hsehv_analysis.iso.clock.StreamClock` first, as in the live
    analyser: a stamp far from the recording's clock (a corrupt time value) is dropped instead of
    cutting the ride in two, a stamp going back is dropped, a real time jump is taken.

    ``dropped``: the reader's running count of samples it dropped (malformed, out of order); with
    the clock's drops, the increase while a run was read becomes that run's ``samples_dropped``.
    ``topic``: copied into every result.
    """
    options = options or AnalysisOptions()
    seg: RunSegmenter | None = None
    clock = StreamClock(jump_s=options.segmenter.jump_s, keep_late=True)  # late rows: prepare() sorts
    notes: list[str] = []
    absent: frozenset[str] = frozenset()
    counted = 0

    def done(s: Segment) -> RunResult:
        nonlocal counted
        s.recording.warnings.extend(notes)
        s.recording.absent = absent
        run = analyse_segment(s, options)
        if topic:
            run.topic = topic
        if seg is not None and any('started during travel' in w for w in run.warnings):
            seg.doubt(f'run {run.index} before this one started during travel: the car may not be at rest')
        now = clock.dropped + (dropped() if dropped is not None else 0)
        by_reader, counted = max(0, now - counted), now
        run.samples_dropped += by_reader
        if by_reader:
            run.warnings.append(
                f'{by_reader} samples dropped while reading (malformed, out of order in a bag, or '
                "stamped far from the recording's clock)"
            )
        return run

    for chunk in chunks:
        if len(chunk) == 0:
            continue
        notes.extend(w for w in chunk.warnings if w not in notes)
        absent = chunk.absent
        if seg is None:
            fs = sample_rate or chunk.sample_rate
            if fs <= 0:
                msg = f'{chunk.source}: cannot determine the sample rate'
                raise RecordingError(msg)
            seg = RunSegmenter(fs, options.segmenter, source=chunk.source)
            if chunk.origin is not None:
                seg.origin = chunk.origin
        times, x, y, z, sound = _on_clock(clock, chunk)
        if times.size:
            for s in seg.push(times, x, y, z, sound):
                yield done(s)
    clock.finish()
    if seg is not None:
        for s in seg.finish():
            yield done(s)


def _on_clock(
    clock: StreamClock, chunk: Recording
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """The chunk's samples that are on the recording's clock: times [s], x, y, z [m/s^2], sound."""
    cols = [chunk.x, chunk.y, chunk.z] + ([chunk.sound] if chunk.sound is not None else [])
    if not np.all(np.isfinite(chunk.times)):
        return chunk.times, *cols[:3], chunk.sound  # refused by prepare() with its own message
    stamps = np.round(np.clip(chunk.times * 1e9, -9e18, 9e18)).astype(np.int64)  # far beyond: far
    kept, rows = clock.push(stamps, np.column_stack(cols))
    if kept.size == stamps.size:
        return chunk.times, *cols[:3], chunk.sound  # the usual case: every sample, unchanged
    if kept.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), None
    sound = rows[:, 3] if chunk.sound is not None else None
    return kept * 1e-9, rows[:, 0], rows[:, 1], rows[:, 2], sound


def analyse(rec: Recording, options: AnalysisOptions | None = None) -> list[RunResult]:
    """Analyse a whole recording; raise NoRunError if it holds no run."""
    if len(rec) == 0:
        msg = f'{rec.source or "recording"} holds no samples'
        raise RecordingError(msg)
    options = options or AnalysisOptions()
    runs = list(iter_runs([rec], options, sample_rate=_nominal_rate(rec)))
    if not runs:
        threshold = options.segmenter.threshold
        msg = f'{rec.source or "recording"}: no run found (no vertical motion above {threshold} m/s^2)'
        raise NoRunError(msg)
    return runs


def _nominal_rate(rec: Recording) -> float:
    if rec.sample_rate > 0:
        return rec.sample_rate
    if len(rec) < 2:
        msg = 'too few samples'
        raise RecordingError(msg)
    return 1.0 / float(np.median(np.diff(rec.times)))


def rec_axis(rec: Recording, axis: str) -> FloatArray:
    """Return one axis of a recording by name."""
    return {'x': rec.x, 'y': rec.y, 'z': rec.z}[axis]
