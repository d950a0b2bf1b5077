"""Boundaries 0-3 of a run: start, start and end of constant speed, stop.

Modes (ISO 18738-1's own placement rule was not available; every result reports its mode):

``velocity_plateau`` (default)
    1 and 2 are the first and last samples with |v| >= fraction * v_max (fraction 0.95).
``jerk``
    1 and 2 are where the acceleration phase ends and the deceleration phase starts.
``distance``
    1 and 2 are where fraction (default 0.25) and 1 - fraction of the travel are covered.
``manual``
    four times given by the user, from the source's first sample.

In every mode but ``manual``, 0 and 3 come from the acceleration: on the smoothed acceleration
the peak of each phase is found on a 0.25 s centred moving average of the 10 Hz low-passed z;
a least-squares line through the edge samples between 80 % and 20 % of that peak is extended to
zero, at the rising edge of the acceleration phase
(boundary 0) and the falling edge of the deceleration phase (boundary 3); in ``jerk`` mode the
same rule on the other edges gives 1 and 2. For constant-jerk profiles this is exact.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.ndimage import uniform_filter1d

from hsehv_analysis.errors import ConfigError, RecordingError
from hsehv_analysis.iso.runs import Segment
from hsehv_analysis.iso.vibration import HalfCycles, PeakToPeak
from hsehv_analysis.recordings.recording import Recording
from hsehv_core.units import MG

FloatArray = npt.NDArray[np.float64]

MODES = ('velocity_plateau', 'jerk', 'distance', 'manual')


@dataclass
class BoundaryOptions:
    """Boundary placement options."""

    mode: str = 'velocity_plateau'
    fraction: float = 0.95
    """velocity_plateau: plateau level as a fraction of v_max."""
    distance_fraction: float = 0.25
    """distance: travel fraction excluded at each end."""
    manual: tuple[float, float, float, float] | None = None
    """manual: the four times [s] from the source's first sample."""

    def __post_init__(self) -> None:
        """Validate."""
        if self.mode not in MODES:
            msg = f'unknown boundary mode {self.mode!r}; expected one of {", ".join(MODES)}'
            raise ConfigError(msg)
        if not (math.isfinite(self.fraction) and 0.5 <= self.fraction < 1.0):
            msg = f'plateau fraction must be in [0.5, 1), got {self.fraction}'
            raise ConfigError(msg)
        if not 0.0 < self.distance_fraction < 0.5:
            msg = f'distance fraction must be in (0, 0.5), got {self.distance_fraction}'
            raise ConfigError(msg)
        if self.mode == 'manual':
            if self.manual is None or len(self.manual) != 4:
                msg = 'manual boundaries need four times t0,t1,t2,t3'
                raise ConfigError(msg)
            if not all(math.isfinite(t) and 0 <= t < 1e9 for t in self.manual):
                msg = f'manual boundaries must be times in [0, 1e9) s from the first sample: {self.manual}'
                raise ConfigError(msg)
            if not all(a < b for a, b in zip(self.manual, self.manual[1:])):
                msg = f'manual boundaries must be increasing, got {self.manual}'
                raise ConfigError(msg)


@dataclass
class Boundaries:
    """Boundary indices into the run arrays and times from the source's first sample."""

    mode: str
    indices: tuple[int, int, int, int]
    times: tuple[float, float, float, float]
    warnings: list[str] = field(default_factory=list)


def _edge(a: FloatArray, peak: int, step: int) -> float:
    """Return the fractional index where the edge from peak in direction step reaches zero.

    A least-squares line through the edge samples between 80 % and 20 % of the peak value is
    extended to zero; vibration on the edge averages out.
    """
    top = a[peak]
    if top <= 0:
        return float(peak)
    # walk from the peak to the first sample below 20 % (or the end); i80: the first below 80 % on the way
    seq = a[peak + 1 :] if step > 0 else a[peak - 1 :: -1] if peak > 0 else a[:0]
    if seq.size == 0:
        return float(peak)
    below = np.flatnonzero(seq < 0.2 * top)
    k = int(below[0]) if below.size else seq.size - 1
    i = peak + step * (k + 1)
    k80 = np.flatnonzero(seq[: k + 1] < 0.8 * top)
    if k80.size == 0:
        return float(i)
    i80 = peak + step * (int(k80[0]) + 1)
    lo, hi = sorted((i80, i))
    idx = np.arange(lo, hi + 1, dtype=np.float64)
    vals = a[lo : hi + 1]
    if idx.size < 3:
        return float(i)
    slope, icpt = np.polyfit(idx, vals, 1)
    if slope == 0 or np.sign(slope) != -np.sign(step):
        return float(i)
    return float(-icpt / slope)


class RunShape:
    """What every boundary rule of one run starts from: speed, the acceleration peaks and the outer edges.

    Computed once per run however many rules are tried (:func:`boundary_sensitivity`).
    """

    def __init__(self, accel: FloatArray, vel: FloatArray, fs: float) -> None:
        self.speed = np.abs(vel)
        self.vmax_i = vmax_i = int(np.argmax(self.speed))
        direction = 1.0 if vel[vmax_i] >= 0 else -1.0
        # Peaks are found on a 0.25 s average; edges are fitted on the 10 Hz signal itself.
        smooth = uniform_filter1d(direction * accel, max(1, round(0.25 * fs)), mode='nearest')
        a = direction * accel
        self.acc_peak = acc_peak = int(np.argmax(smooth[: vmax_i + 1]))
        self.dec_peak = dec_peak = vmax_i + int(np.argmax(-smooth[vmax_i:]))
        self.sa = sa = a.copy()
        sa[acc_peak] = smooth[acc_peak]
        self.sd = sd = -a
        sd[dec_peak] = -smooth[dec_peak]
        self.e0 = _edge(sa, acc_peak, -1)
        self.e3 = _edge(sd, dec_peak, +1)
        self._jerk: tuple[float, float] | None = None

    def jerk_edges(self) -> tuple[float, float]:
        """Boundaries 1 and 2 of the jerk rule (fractional indices)."""
        if self._jerk is None:
            self._jerk = (_edge(self.sa, self.acc_peak, +1), _edge(self.sd, self.dec_peak, -1))
        return self._jerk


def place_boundaries(
    times: FloatArray,
    accel: FloatArray,
    vel: FloatArray,
    dist: FloatArray,
    fs: float,
    options: BoundaryOptions,
    *,
    shape: RunShape | None = None,
) -> Boundaries:
    """Place boundaries 0-3 on one run.

    Args:
        times: Sample times relative to the source's first sample [s].
        accel: 10 Hz low-passed vertical acceleration [m/s^2].
        vel: Vertical velocity [m/s].
        dist: Travelled height [m].
        fs: Sample rate [Hz].
        options: Mode and parameters.
        shape: The run's shape, if the caller has it already (it is computed here otherwise).

    """
    n = times.size
    warnings: list[str] = []
    if options.mode == 'manual':
        assert options.manual is not None
        idx = [int(np.clip(np.searchsorted(times, t), 0, n - 1)) for t in options.manual]
        slack = 1.5 / fs
        if options.manual[0] < times[0] - slack or options.manual[3] > times[-1] + slack:
            warnings.append('manual boundaries outside the run data were clipped to it')
    else:
        shape = shape if shape is not None else RunShape(accel, vel, fs)
        speed, vmax_i, e0, e3 = shape.speed, shape.vmax_i, shape.e0, shape.e3
        if options.mode == 'jerk':
            e1, e2 = shape.jerk_edges()
        elif options.mode == 'velocity_plateau':
            plateau = np.nonzero(speed >= options.fraction * speed[vmax_i])[0]
            e1, e2 = float(plateau[0]), float(plateau[-1])
        else:
            i0c = int(np.clip(round(e0), 0, n - 1))
            i3c = int(np.clip(round(e3), 0, n - 1))
            travel = np.abs(dist - dist[i0c])
            total = travel[i3c]
            e1 = float(i0c + np.searchsorted(travel[i0c : i3c + 1], options.distance_fraction * total))
            e2 = float(i0c + np.searchsorted(travel[i0c : i3c + 1], (1 - options.distance_fraction) * total))
        edges = [min(max(e, 0.0), n - 1.0) for e in (e0, e1, e2, e3)]
        edges[1] = max(edges[1], edges[0])
        edges[2] = max(edges[2], edges[1])
        edges[3] = max(edges[3], edges[2])
        idx = [int(round(e)) for e in edges]
        tf = np.interp(edges, np.arange(n), times).tolist()
        span = tf[2] - tf[1]
        if span <= 0:
            warnings.append('no constant-speed region: vibration and sound statistics are empty')
        elif span < 2.0:
            warnings.append(f'short constant-speed region ({span:.2f} s)')
        return Boundaries(options.mode, tuple(idx), tuple(tf), warnings)  # type: ignore[arg-type]
    tm = tuple(float(times[i]) for i in idx)
    if tm[2] - tm[1] < 2.0:
        warnings.append(f'short constant-speed region ({tm[2] - tm[1]:.2f} s)')
    return Boundaries(options.mode, tuple(idx), tm, warnings)  # type: ignore[arg-type]


ADMISSIBLE_FRACTIONS = (0.90, 0.92, 0.94, 0.95, 0.96, 0.98)
"""Plateau fractions over which the boundary sensitivity is stated (with the jerk rule)."""
SENSITIVITY_LIMIT = 0.05
"""Relative spread of max pk-pk or A95 across the rules above which a run is warned about."""
_METRICS = (('max_pkpk', 'max pk-pk'), ('a95', 'A95'))


@dataclass
class Sensitivity:
    """Range of the vibration statistics across the admissible boundary rules."""

    rules: list[str]
    """The rules tried: "velocity_plateau 0.90" ... "velocity_plateau 0.98", "jerk"."""
    ranges: dict[str, dict[str, tuple[float, float]]]
    """axis -> metric ("max_pkpk", "a95") -> (lowest, highest) [m/s^2], the reported value included."""
    spread: dict[str, dict[str, float]]
    """axis -> metric -> (highest - lowest) / reported value [1]."""
    limit: float = SENSITIVITY_LIMIT
    warnings: list[str] = field(default_factory=list)


def boundary_sensitivity(
    times: FloatArray,
    accel: FloatArray,
    vel: FloatArray,
    dist: FloatArray,
    fs: float,
    weighted: dict[str, FloatArray],
    reported: dict[str, PeakToPeak],
    *,
    hysteresis: float = 0.0,
    cycles: dict[str, HalfCycles] | None = None,
    shape: RunShape | None = None,
) -> Sensitivity:
    """Recompute max pk-pk and A95 with boundaries 1 and 2 from every admissible rule.

    The rules are the velocity plateau at fractions 0.90-0.98 of v_max and the jerk rule; the range
    of each statistic includes the reported value. A spread above 5 % of the reported value is
    warned about: the result then depends on where the constant-speed region is taken to begin or end.

    ``cycles`` (the half-cycles of each weighted signal) and ``shape`` (the run's shape) are what the
    caller has already computed for the reported value; without them they are computed here.
    """
    rules = [BoundaryOptions('velocity_plateau', fraction=f) for f in ADMISSIBLE_FRACTIONS]
    rules.append(BoundaryOptions('jerk'))
    names = [f'velocity_plateau {r.fraction:.2f}' if r.mode == 'velocity_plateau' else r.mode for r in rules]
    axes = [a for a, pp in reported.items() if math.isfinite(pp.max_pkpk) and a in weighted]
    values: dict[str, dict[str, list[float]]] = {
        a: {'max_pkpk': [reported[a].max_pkpk], 'a95': [reported[a].a95]} for a in axes
    }
    seen: dict[tuple[str, int, int], PeakToPeak] = {}  # rules that place the same boundaries: computed once
    if shape is None:
        try:
            shape = RunShape(accel, vel, fs)
        except (ValueError, IndexError):
            shape = None
    cycles = dict(cycles or {})
    for a in axes:
        if a not in cycles:
            cycles[a] = HalfCycles(weighted[a], hysteresis=hysteresis)
    for rule in rules:
        try:
            if shape is None:
                raise ValueError('no run shape')  # as place_boundaries would for every rule
            b = place_boundaries(times, accel, vel, dist, fs, rule, shape=shape)
        except (ValueError, IndexError):
            continue
        _, i1, i2, _ = b.indices
        for a in axes:
            key = (a, i1, i2)
            if key not in seen:
                seen[key] = cycles[a].window(i1, i2, fs)
            pp = seen[key]
            if math.isfinite(pp.max_pkpk):
                values[a]['max_pkpk'].append(pp.max_pkpk)
                values[a]['a95'].append(pp.a95)
    ranges: dict[str, dict[str, tuple[float, float]]] = {}
    spread: dict[str, dict[str, float]] = {}
    over = []
    for a in axes:
        ranges[a], spread[a] = {}, {}
        for key, label in _METRICS:
            lo, hi = min(values[a][key]), max(values[a][key])
            ref = getattr(reported[a], key)
            rel = (hi - lo) / ref if ref > 0 else math.nan
            ranges[a][key] = (lo, hi)
            spread[a][key] = rel
            if rel > SENSITIVITY_LIMIT:
                over.append(f'{a.upper()} {label} {lo / MG:.2f}-{hi / MG:.2f} mg ({100 * rel:.0f} %)')
    warnings = []
    if over:
        fractions = f'{ADMISSIBLE_FRACTIONS[0]:.2f}-{ADMISSIBLE_FRACTIONS[-1]:.2f}'
        warnings.append(
            f'boundary sensitivity: {", ".join(over)} across plateau fractions {fractions} and '
            'the jerk rule: the result depends on where boundaries 1 and 2 are placed'
        )
    return Sensitivity(names, ranges, spread, warnings=warnings)


MANUAL_REST_S = 1.0
"""With manual boundaries: length of the window that gives the rest level [s]."""
MANUAL_SEARCH_S = 3.0
"""With manual boundaries: the rest window is the stillest one within this time before boundary 0
or after boundary 3 [s]."""
MANUAL_POST_S = 0.5
"""With manual boundaries: samples kept after boundary 3 [s]."""


def manual_segment(chunks: Iterable[Recording], options: BoundaryOptions) -> Segment:
    """Return the run that manual boundaries define, with its rest level.

    The run holds the samples from boundary 0 (the car is at rest there, velocity 0) to
    MANUAL_POST_S after boundary 3 (times from the source's first sample). The rest level is the
    mean over the stillest MANUAL_REST_S window (lowest spread of z) within MANUAL_SEARCH_S before
    boundary 0 or after boundary 3. Run detection is not used: handling of the sensor before or
    after the ride does not enter, and every gravity option applies to the same run.
    """
    assert options.manual is not None
    t0, _, _, t3 = options.manual
    lo, hi = t0 - MANUAL_SEARCH_S, t3 + MANUAL_SEARCH_S
    parts: list[Recording] = []
    origin = None
    source = ''
    notes: list[str] = []
    absent: frozenset[str] = frozenset()
    last = -math.inf
    for rec in chunks:
        if len(rec) == 0:
            continue
        if origin is None:
            origin = float(rec.origin if rec.origin is not None else rec.times[0])
            source = rec.source
        notes.extend(w for w in rec.warnings if w not in notes)
        absent = rec.absent
        rel = rec.times - origin
        last = max(last, float(rel.max()))
        idx = np.flatnonzero((rel >= lo) & (rel <= hi))
        if idx.size:
            parts.append(
                Recording(
                    rec.times[idx],
                    rec.x[idx],
                    rec.y[idx],
                    rec.z[idx],
                    sound=None if rec.sound is None else rec.sound[idx],
                    source=rec.source,
                    sample_rate=rec.sample_rate,
                    origin=origin,
                )
            )
        if rel.min() > hi:
            break
    cols = [
        np.concatenate([getattr(p, k) for p in parts]) if parts else np.zeros(0)
        for k in ('times', 'x', 'y', 'z')
    ]
    rel = cols[0] - (origin or 0.0)
    run = (rel >= t0) & (rel <= t3 + MANUAL_POST_S)
    if run.sum() < 8:
        msg = (
            f'{source or "recording"}: manual boundaries {t0:g}-{t3:g} s hold {int(run.sum())} samples '
            f'(the recording spans 0-{last:.3f} s)'
        )
        raise RecordingError(msg)
    order = np.argsort(rel, kind='stable')
    baseline = _stillest(rel[order], [c[order] for c in cols[1:]], (t0 - MANUAL_SEARCH_S, t0), (t3, hi))
    if baseline is None:
        msg = (
            f'{source}: manual boundaries leave no {MANUAL_REST_S:g} s of rest within '
            f'{MANUAL_SEARCH_S:g} s before boundary 0 or after boundary 3 to measure the rest level; '
            'use --gravity VALUE or none'
        )
        raise RecordingError(msg)
    sound = np.concatenate([p.sound for p in parts])[run] if parts[0].sound is not None else None
    rec = Recording(
        cols[0][run],
        cols[1][run],
        cols[2][run],
        cols[3][run],
        sound=sound,
        source=source,
        sample_rate=parts[0].sample_rate,
        origin=origin,
        warnings=notes,
        absent=absent,
    )
    seg_notes = []
    complete = bool(last >= t3)
    if not complete:
        seg_notes.append(
            f'recording ends at {last:.3f} s, before manual boundary 3 ({t3:g} s): run incomplete'
        )
    return Segment(rec, baseline, complete, 0, seg_notes)


def _stillest(
    rel: FloatArray,
    cols: list[FloatArray],
    *spans: tuple[float, float],
) -> tuple[float, float, float] | None:
    """Mean of x, y, z over the MANUAL_REST_S window with the lowest spread of z within the spans."""
    best = None
    for a, b in spans:
        start = a
        while start + MANUAL_REST_S <= b + 1e-9:
            i, j = np.searchsorted(rel, [start, start + MANUAL_REST_S])
            if j - i >= 4:
                spread = float(np.std(cols[2][i:j]))
                if best is None or spread < best[0]:
                    best = (spread, i, j)
            start += 0.25
    if best is None:
        return None
    _, i, j = best
    return tuple(float(np.mean(c[i:j])) for c in cols)  # type: ignore[return-value]


__all__ = [
    'ADMISSIBLE_FRACTIONS',
    'MODES',
    'SENSITIVITY_LIMIT',
    'Boundaries',
    'BoundaryOptions',
    'RunShape',
    'Sensitivity',
    'boundary_sensitivity',
    'manual_segment',
    'place_boundaries',
]
